"""Seed 000's opening example: maximise x² for an 8-bit x (the answer is 255, fitness 65025).

``x_squared.initial`` seeds generation 0 with given parents; the rest of generation 0 are
their children by one-point crossover, as in the seed's table (200 and 86 give 72 and 214).
``[200, 86]`` with crossover only and a population of 4 replays the seed's inbreeding story:
the ones of 11001000 and 01010110 can never make 255 (at best 11011110 = 222). The parents
may be given as numbers or, as the seed writes them, as bit strings: ``["11001000", "01010110"]``.

``x_squared.curve = "two-peaks"`` swaps x² for the seed's curve with two peaks ("If instead of
the fitness in our example the fitness would be a curve like this", same section): its
picture is lost, so the curve is ours (:func:`two_peaks`, docs/seed000.md), a lower peak at
x = 64 and the higher one at x = 192, one flip of the top bit apart, the "jump" that mutation
can make.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator

from ..genomes import BitSpace, bits_to_int, int_to_bits
from ..genomes.operators import crossover
from ..problem import Environment, EvalResult
from ..settings import Section

#: The two-peak curve (seed 000, "Genetic Algorithms"): where its peaks are, how high and wide.
#: For 8 bits; other widths stretch it over [0, 2**bits - 1] by x's fraction of the range.
WRONG_PEAK, RIGHT_PEAK = 64.0, 192.0
WRONG_HEIGHT, RIGHT_HEIGHT = 75.0, 100.0
PEAK_WIDTH = 24.0


def two_peaks(x: np.ndarray, bits: int = 8) -> np.ndarray:
    """Two Gaussian peaks: 75 at x = 64 (the wrong one), 100 at x = 192 (the right one),
    each with standard deviation 24, for 8-bit x. Fitness is the sum of the two, so the
    valley between them (at x = 126, fitness 4.9) is never quite 0."""
    u = np.asarray(x, dtype=np.float64) * (255.0 / ((1 << bits) - 1))
    return (WRONG_HEIGHT * np.exp(-0.5 * ((u - WRONG_PEAK) / PEAK_WIDTH) ** 2)
            + RIGHT_HEIGHT * np.exp(-0.5 * ((u - RIGHT_PEAK) / PEAK_WIDTH) ** 2))


def on_right_peak(x: np.ndarray, bits: int = 8) -> np.ndarray:
    """Whether each x lies on the right (higher) peak's side of the valley between them."""
    xs = np.arange(1 << bits)
    f = two_peaks(xs, bits)
    lo, hi = (int(round(p * ((1 << bits) - 1) / 255.0)) for p in (WRONG_PEAK, RIGHT_PEAK))
    valley = lo + int(np.argmin(f[lo:hi + 1]))
    return np.asarray(x) > valley


class XSquaredSection(Section):
    bits: int = Field(8, ge=1, le=62)
    #: The fitness of x: ``square`` (x²) or ``two-peaks`` (:func:`two_peaks`).
    curve: Literal["square", "two-peaks"] = "square"
    #: Numbers that make up generation 0 (cycled to fill the population); empty = random.
    #: Each is an integer or a string of ``bits`` 0s and 1s ("11001000" = 200).
    initial: list[int] = Field(default_factory=list)

    @field_validator("initial", mode="before")
    @classmethod
    def _bit_strings(cls, v: Any, info: ValidationInfo) -> Any:
        bits = info.data.get("bits")
        if not isinstance(v, list) or bits is None:  # pydantic reports a bad list or bits
            return v
        out = []
        for i, x in enumerate(v):
            if isinstance(x, str):
                if len(x) != bits or set(x) - {"0", "1"}:
                    raise ValueError(f"x_squared.initial[{i}] = {x!r}: must be an integer in "
                                     f"[0, {(1 << bits) - 1}] or a string of {bits} bits "
                                     "(0 or 1)")
                x = int(x, 2)
            out.append(x)
        return out

    @model_validator(mode="after")
    def _initial_fits(self) -> XSquaredSection:
        limit = (1 << self.bits) - 1
        for i, x in enumerate(self.initial):
            if not 0 <= x <= limit:
                # 11001000 written without quotes is a (decimal) integer, not bits.
                hint = (f"; as bits, write it as a string: \"{x}\""
                        if len(str(x)) == self.bits and set(str(x)) <= {"0", "1"} else "")
                raise ValueError(f"x_squared.initial[{i}] = {x}: must be in [0, {limit}] "
                                 f"({self.bits} bits){hint}")
        return self


class XSquaredSettings(Section):
    x_squared: XSquaredSection = Field(default_factory=XSquaredSection)  # type: ignore[arg-type]


class XSquared(Environment):
    #: A pure function of the settings and each individual's key.
    seeded: ClassVar[bool] = False
    Settings = XSquaredSettings

    @property
    def space(self) -> BitSpace:
        return BitSpace(self.settings.x_squared.bits)

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        s = self.settings.x_squared
        if not s.initial:
            return self.space.sample(rng, n)
        parents = int_to_bits(s.initial[:n], s.bits)
        rows = [parents]
        have = len(parents)
        i = 0
        while have < n:
            a = parents[i % len(parents)][None]
            b = parents[(i + 1) % len(parents)][None]
            c1, c2 = crossover(rng, a, b, "one_point", 1.0)  # a certain one-point cross
            kids = np.concatenate([c1, c2])[: n - have]
            rows.append(kids)
            have += len(kids)
            i += 1
        return np.concatenate(rows)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        x = bits_to_int(genomes).astype(np.float64)
        s = self.settings.x_squared
        if s.curve == "two-peaks":
            return EvalResult(two_peaks(x, s.bits))
        return EvalResult(x * x)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        s = self.settings.x_squared
        x = int(bits_to_int(genome[None])[0])
        out: dict[str, Any] = {"x": x, "bits": "".join(map(str, genome.tolist()))}
        if s.curve == "two-peaks":
            return out | {"fitness": float(two_peaks(np.array([x]), s.bits)[0]),
                          "right_peak": bool(on_right_peak(np.array([x]), s.bits)[0])}
        return out | {"x_squared": x * x}
