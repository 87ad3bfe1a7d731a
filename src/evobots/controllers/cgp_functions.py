"""CGP node functions and the function sets of seed 002 (4.2.1), plus the literature's.

Every function takes up to two source values ``a``, ``b`` (float64 arrays of one shape),
the node's parameters mapped to floats (``p`` with a last axis of two) and the time ``t``
(seconds, broadcastable to ``a``), and returns an array of ``a``'s shape. "Protected"
functions never return NaN or inf: division by (nearly) zero gives 0, as in Miller and
Harding's controller (seed 002, 2.3.1), logarithms of (nearly) zero give 0, and exp's
argument is capped.

**The wave node (seed 002, 4.2.1).** It "takes no inputs ... varies in a sine wave form
according to the current simulation time, and the set values for the attack and decay of
the wave", a conversion of the thesis's earlier sine-gait controller. This reading: a
periodic wave in [-1, 1] that rises from -1 to +1 along half a cosine in ``attack``
seconds, then falls back along half a cosine in ``decay`` seconds, so its period is
``attack + decay`` and equal values give a plain sine. Both are evolvable node parameters
in ``WAVE_SECONDS`` (s); the ``two-sine`` set's second wave node (4.6) is the same wave
half a cycle earlier.

**The constant node** "gives one evolved integer as output". ``const`` maps its parameter
onto a float in [-1, 1] instead; ``const-int`` (the ``const-integer`` set, which the thesis
sweeps use) gives the integer: one of ``CONST_INTEGERS`` (-10..10), each about equally
likely. The thesis gives no range: its nodes are three genes long (function and two sources,
3.3.1), so its integer is probably a spare gene's value; ours is the node's parameter.

**The second wave node (seed 002, 4.6.1)** "uses all the same settings as the first, but
the phase is half a cycle earlier". ``wave2`` (the ``two-sine`` set) is a wave half a cycle
earlier with its own evolved attack and decay. ``wave2-shared`` (the ``two-sine-shared`` set,
used by the thesis sweeps) is the thesis's: it takes the attack and decay of the graph's
first active ``wave`` node (the lowest-numbered), so the two run exactly half a cycle apart;
only a graph without an active ``wave`` node gives it its own. A function's ``shares`` names
whose parameters it takes this way; the kernels apply it when they decode a batch.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

#: Range (s) of a wave node's attack and decay parameters.
WAVE_SECONDS = (0.1, 2.5)
#: The integers ``const-int`` gives (seed 002, 4.2.1: "one evolved integer").
CONST_INTEGERS = (-10, 10)
#: Below this magnitude a divisor or a logarithm's argument counts as zero.
TINY = 1e-9
#: exp's argument is capped here (e^20 is about 5e8).
EXP_CAP = 20.0

Fn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Function:
    """A node function: its name in diagrams and exports, arity, and what it computes."""

    name: str
    arity: int
    fn: Fn
    #: Whether it reads its parameters (wave attack/decay, the constant's value).
    params: bool = False
    #: C and Python expressions of it (``{a}``, ``{b}``, ``{p0}``, ``{p1}``, ``{t}``), for
    #: code export; helpers they call are defined by the exporter.
    c: str = ""
    py: str = ""
    #: Takes its parameters from the graph's first active node of this function, when the
    #: graph has one (``wave2-shared``: the first wave's attack and decay, seed 002 4.6.1).
    shares: str | None = None


def _div(a: np.ndarray, b: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
    safe = np.abs(b) > TINY
    return np.where(safe, a / np.where(safe, b, 1.0), 0.0)


def _log(base: Callable[[np.ndarray], np.ndarray]) -> Fn:
    def f(a: np.ndarray, b: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        m = np.abs(a)
        safe = m > TINY
        return np.where(safe, base(np.where(safe, m, 1.0)), 0.0)

    return f


def wave(t: np.ndarray, attack: np.ndarray, decay: np.ndarray) -> np.ndarray:
    """The wave node's value at time ``t`` (see the module docstring)."""
    period = attack + decay
    tau = np.mod(t, period)
    rising = tau < attack
    up = -np.cos(np.pi * tau / attack)
    down = np.cos(np.pi * (tau - attack) / decay)
    return np.where(rising, up, down)


def _param(p: np.ndarray, i: int) -> np.ndarray:
    return p[..., i]


def _wave(shift: float) -> Fn:
    def f(a: np.ndarray, b: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        attack, decay = _seconds(_param(p, 0)), _seconds(_param(p, 1))
        return np.broadcast_to(wave(t + shift * (attack + decay), attack, decay), a.shape)

    return f


def _const_int(a: np.ndarray, b: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
    lo, hi = CONST_INTEGERS
    span = float(hi - lo)
    return np.broadcast_to(np.minimum(np.floor(_param(p, 0) * (span + 1.0)), span) + lo,
                           a.shape)


def _seconds(u: np.ndarray) -> np.ndarray:
    lo, hi = WAVE_SECONDS
    return lo + (hi - lo) * u


FUNCTIONS: dict[str, Function] = {f.name: f for f in [
    Function("add", 2, lambda a, b, p, t: a + b, c="({a} + {b})", py="({a} + {b})"),
    Function("sub", 2, lambda a, b, p, t: a - b, c="({a} - {b})", py="({a} - {b})"),
    Function("mul", 2, lambda a, b, p, t: a * b, c="({a} * {b})", py="({a} * {b})"),
    Function("div", 2, _div, c="pdiv({a}, {b})", py="pdiv({a}, {b})"),
    Function("min", 2, lambda a, b, p, t: np.minimum(a, b), c="fmin({a}, {b})",
             py="min({a}, {b})"),
    Function("max", 2, lambda a, b, p, t: np.maximum(a, b), c="fmax({a}, {b})",
             py="max({a}, {b})"),
    Function("wave", 0, _wave(0.0), params=True, c="wave({t}, {p0}, {p1}, 0.0)",
             py="wave({t}, {p0}, {p1}, 0.0)"),
    Function("wave2", 0, _wave(0.5), params=True, c="wave({t}, {p0}, {p1}, 0.5)",
             py="wave({t}, {p0}, {p1}, 0.5)"),
    Function("const", 0, lambda a, b, p, t: np.broadcast_to(2.0 * _param(p, 0) - 1.0, a.shape),
             params=True, c="(2.0 * {p0} - 1.0)", py="(2.0 * {p0} - 1.0)"),
    Function("wave2-shared", 0, _wave(0.5), params=True, shares="wave",
             c="wave({t}, {p0}, {p1}, 0.5)", py="wave({t}, {p0}, {p1}, 0.5)"),
    Function("const-int", 0, _const_int, params=True,
             c=f"(fmin(floor({{p0}} * {CONST_INTEGERS[1] - CONST_INTEGERS[0] + 1}.0), "
               f"{CONST_INTEGERS[1] - CONST_INTEGERS[0]}.0) + {CONST_INTEGERS[0]}.0)",
             py=f"(min(math.floor({{p0}} * {CONST_INTEGERS[1] - CONST_INTEGERS[0] + 1}.0), "
                f"{CONST_INTEGERS[1] - CONST_INTEGERS[0]}.0) + {CONST_INTEGERS[0]}.0)"),
    Function("abs", 1, lambda a, b, p, t: np.abs(a), c="fabs({a})", py="abs({a})"),
    Function("compare", 2, lambda a, b, p, t: np.sign(a - b), c="cmp({a}, {b})",
             py="cmp({a}, {b})"),
    Function("sin", 2, lambda a, b, p, t: np.sin(a + b), c="sin({a} + {b})",
             py="math.sin({a} + {b})"),
    Function("cos", 2, lambda a, b, p, t: np.cos(a + b), c="cos({a} + {b})",
             py="math.cos({a} + {b})"),
    Function("exp", 1, lambda a, b, p, t: np.exp(np.minimum(a, EXP_CAP)), c="pexp({a})",
             py="pexp({a})"),
    Function("ln", 1, _log(np.log), c="plog({a})", py="plog({a})"),
    Function("log10", 1, _log(np.log10), c="plog10({a})", py="plog10({a})"),
    # Boolean functions on 0/1 values (the literature's parity benchmarks).
    Function("and", 2, lambda a, b, p, t: a * b, c="({a} * {b})", py="({a} * {b})"),
    Function("or", 2, lambda a, b, p, t: a + b - a * b, c="({a} + {b} - {a} * {b})",
             py="({a} + {b} - {a} * {b})"),
    Function("nand", 2, lambda a, b, p, t: 1.0 - a * b, c="(1.0 - {a} * {b})",
             py="(1.0 - {a} * {b})"),
    Function("nor", 2, lambda a, b, p, t: 1.0 - (a + b - a * b),
             c="(1.0 - ({a} + {b} - {a} * {b}))", py="(1.0 - ({a} + {b} - {a} * {b}))"),
    Function("xor", 2, lambda a, b, p, t: np.abs(a - b), c="fabs({a} - {b})",
             py="abs({a} - {b})"),
]}

_BASIC = ("add", "sub", "mul", "div", "wave", "min", "max")
#: The named function sets. Seed 002's (4.2.1) all hold the basic set; ``two-sine`` (4.6)
#: adds the second wave node to whichever sets it is combined with; ``const-integer`` and
#: ``two-sine-shared`` are the thesis's own constant and second wave (see above).
FUNCTION_SETS: dict[str, tuple[str, ...]] = {
    "basic": _BASIC,
    "const": (*_BASIC, "const"),
    "const-integer": (*_BASIC, "const-int"),
    "compare": (*_BASIC, "abs", "compare"),
    "sincos": (*_BASIC, "sin", "cos"),
    "log": (*_BASIC, "exp", "ln", "log10"),
    "two-sine": (*_BASIC, "wave2"),
    "two-sine-shared": (*_BASIC, "wave2-shared"),
    "boolean": ("and", "or", "nand", "nor"),
    "boolean-xor": ("and", "or", "nand", "nor", "xor"),
    "arithmetic": ("add", "sub", "mul", "div"),
}


def function_table(sets: str | Sequence[str]) -> tuple[Function, ...]:
    """The functions of one or more named sets, in a fixed order, each once."""
    names = [sets] if isinstance(sets, str) else list(sets)
    out: list[str] = []
    for name in names:
        for f in FUNCTION_SETS[name]:
            if f not in out:
                out.append(f)
    return tuple(FUNCTIONS[f] for f in out)
