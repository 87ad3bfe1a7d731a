"""A terrain's random family: the worlds a run trains on when its terrain varies, and the
held-out worlds a champion is tested on.

Seed 001 (6.2) asks for "more complex environments with greater variability"; seed 000
moved its light between generations so that a Scout could not learn one field by heart. A
:class:`TerrainFamily` says how far each parameter of a :class:`~evobots.sim.terrain.TerrainSpec`
may stray, and :func:`draw` turns one random generator into one world of the family:

- every kind: the ground's grip, a factor in ``friction`` on every contact;
- ``stairs``: each step's ``rise`` (the height of the whole flight with it);
- ``room`` and ``corridor``: how many boxes, the tallest box (``box_height`` bounds it),
  and a fresh layout;
- ``mountain``: the peak's height and its spread ``sigma`` (and a fresh layout of rocks);
- ``flat`` and ``pile``: the grip only.

The draw takes a fixed count of numbers for the parameters before the layout's, so a world
is a pure function of the generator's state; who seeds the generator (the run seed and the
generation, the evaluation key, or a held-out stream no run trains on) decides whether a
world changes per generation, per evaluation or never (:func:`held_out`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .terrain import Terrain, TerrainSpec

#: The stream of :func:`held_out`'s worlds, apart from every seed a run draws from: every
#: run, whatever its seed, is tested on the same worlds.
HELD_OUT_STREAM = 0x4E1D


@dataclass(frozen=True)
class TerrainFamily:
    """The [low, high] ranges a varied world's parameters are drawn from, uniformly."""

    friction: tuple[float, float] = (0.6, 1.4)
    rise: tuple[float, float] = (0.01, 0.04)
    boxes: tuple[int, int] = (10, 40)
    box_height: tuple[float, float] = (0.05, 0.15)
    peak: tuple[float, float] = (3.0, 6.0)
    sigma: tuple[float, float] = (1.5, 3.5)

    def __post_init__(self) -> None:
        for name in ("friction", "rise", "boxes", "box_height", "peak", "sigma"):
            lo, hi = getattr(self, name)
            if not (0 <= lo <= hi and math.isfinite(hi)):
                raise ValueError(f"{name} = [{lo}, {hi}]: must be [low, high] with "
                                 "0 <= low <= high")
        if self.friction[0] <= 0:
            raise ValueError(f"friction = {list(self.friction)}: the low end must be > 0")


def draw_spec(base: TerrainSpec, family: TerrainFamily,
              rng: np.random.Generator) -> tuple[TerrainSpec, float]:
    """The spec of one world of ``base``'s family, and its friction factor."""
    # One number per parameter, whatever the kind, so the layout's numbers that follow
    # start at the same place for every kind.
    u = rng.uniform(0.0, 1.0, 6)

    def at(r: tuple[float, float], x: float) -> float:
        return float(r[0] + (r[1] - r[0]) * x)

    friction = at(family.friction, u[0])
    spec = base
    if base.kind == "stairs":
        spec = replace(base, rise=at(family.rise, u[1]))
    elif base.kind in ("room", "corridor"):
        lo, hi = family.boxes
        tallest = at(family.box_height, u[3])
        spec = replace(base, boxes=int(lo + min(int(u[2] * (hi - lo + 1)), hi - lo)),
                       box_height=(min(base.box_height[0], tallest), tallest))
    elif base.kind == "mountain":
        spec = replace(base, peak=at(family.peak, u[4]), sigma=at(family.sigma, u[5]))
    return spec, friction


def draw(base: TerrainSpec, family: TerrainFamily, rng: np.random.Generator) -> Terrain:
    """One world of ``base``'s family, drawn (parameters, then layout) from ``rng``."""
    spec, friction = draw_spec(base, family, rng)
    terrain = spec.build(rng if spec.random else None)
    return replace(terrain, name=f"{terrain.name} {describe(spec, friction)}",
                   friction=friction)


def describe(spec: TerrainSpec, friction: float) -> str:
    """The drawn parameters of a world, as its name shows them."""
    words = [f"friction={friction:.3f}"]
    if spec.kind == "stairs":
        words.append(f"rise={spec.rise:.4f}")
    elif spec.kind in ("room", "corridor"):
        words += [f"boxes={spec.boxes}", f"box_height={spec.box_height[1]:.3f}"]
    elif spec.kind == "mountain":
        words += [f"peak={spec.peak:.3f}", f"sigma={spec.sigma:.3f}"]
    return " ".join(words)


def held_out(base: TerrainSpec, family: TerrainFamily, n: int) -> list[Terrain]:
    """``n`` worlds of the family that no run trains on: drawn from a stream of their own,
    the same for every run, so that champions of different runs meet the same tests."""
    return [draw(base, family, np.random.default_rng(np.random.SeedSequence(
        [HELD_OUT_STREAM, i]))) for i in range(n)]
