"""Engine-neutral terrains: a ground plane plus static boxes, built from a few lines of config.

A :class:`TerrainSpec` (kind and parameters, a frozen dataclass) is turned into a concrete
:class:`Terrain` (the list of boxes) by :meth:`TerrainSpec.build`, which takes a numpy RNG for
the random kinds. Whether a random terrain is laid out once per run or anew per individual is
the caller's choice of RNG (the environment seeds it from the run seed or from the evaluation key).

Kinds (thesis section 3.2.1):

- ``flat``: the ground plane only.
- ``stairs``: a square ring of ``steps`` steps around the start, each ``rise`` higher than the
  last and ``tread`` deep, the first at ``start`` from the centre (3.2.1: 5 steps, 2.5 cm rise,
  20 cm tread; 4.7's variant is the same ring with 40 cm between steps: ``tread = 0.4``).
  The top step is a plateau ``top`` wide.
- ``room``: ``boxes`` random boxes in a walled square room ``size`` metres across, none within
  ``free_radius`` of the start (Parker's 3 m arena with 30 cm boxes, scaled to the thesis's
  5 m walls).
- ``corridor``: a walled corridor along +x, ``width`` wide and ``length`` long, with ``boxes``
  random boxes beyond ``free_radius``.
- ``pile``: the same corridor ending in a hand-designed pile of boxes to climb.
- ``mountain``: seed 001's arena, a walled square ``arena`` metres across with a Gaussian
  mountain in the middle, ``peak`` high with spread ``sigma`` over a ``mountain_size`` square
  (the shape of the creature framework's ``gaussian_pyramid`` mesh), as a
  :class:`Heightfield` sampled every ``resolution`` metres; ``rocks`` random boxes may be
  scattered around it. Creatures start at ``start_xy`` (the framework's (5, -4)).

A built :class:`Terrain` round-trips through JSON (:meth:`Terrain.to_json`,
:meth:`Terrain.from_json`), so a replay carries the very layout it ran on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .jsonable import JsonDataclass

TerrainKind = Literal["flat", "stairs", "room", "corridor", "pile", "mountain",
                      "framework-mountain"]

STEP_RGBA = (0.55, 0.6, 0.7, 1.0)
BOX_RGBA = (0.75, 0.55, 0.35, 1.0)
WALL_RGBA = (0.6, 0.6, 0.6, 1.0)
MOUNTAIN_RGBA = (0.45, 0.55, 0.35, 1.0)


@dataclass(frozen=True)
class Box:
    """A static box: centre ``pos``, half extents ``size``, turned ``yaw`` rad about z."""

    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = BOX_RGBA
    name: str = ""

    def footprint_distance(self, x: float, y: float) -> float:
        """Horizontal distance from (x, y) to this box's footprint (0 inside)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.pos[0], y - self.pos[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ox, oy = max(abs(lx) - self.size[0], 0.0), max(abs(ly) - self.size[1], 0.0)
        return math.hypot(ox, oy)

    @property
    def top(self) -> float:
        return self.pos[2] + self.size[2]


@dataclass(frozen=True)
class Heightfield:
    """A height map on the ground plane, centred at ``pos`` and ``2 * half`` metres across.

    ``heights`` holds ``rows * cols`` values in metres, row-major, row 0 at the lowest y and
    column 0 at the lowest x, the samples spread evenly from edge to edge (MuJoCo's
    ``hfield`` and PyBullet's ``GEOM_HEIGHTFIELD`` both take this grid). Between samples the
    surface is the bilinear interpolation, as :meth:`height_at` computes it.
    """

    rows: int
    cols: int
    half: tuple[float, float]
    heights: tuple[float, ...]
    pos: tuple[float, float] = (0.0, 0.0)
    rgba: tuple[float, float, float, float] = MOUNTAIN_RGBA

    def __post_init__(self) -> None:
        if self.rows < 2 or self.cols < 2 or len(self.heights) != self.rows * self.cols:
            raise ValueError(f"heightfield: {len(self.heights)} heights for a "
                             f"{self.rows}×{self.cols} grid (at least 2×2)")
        if min(self.half) <= 0 or min(self.heights) < 0:
            raise ValueError("heightfield: sizes must be > 0 and heights >= 0")

    def grid(self) -> np.ndarray:
        """Heights as a ``(rows, cols)`` array (m)."""
        return np.asarray(self.heights, dtype=np.float64).reshape(self.rows, self.cols)

    @property
    def top(self) -> float:
        return max(self.heights)

    def height_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Surface height (m) under world points (0 off the field), bilinear between samples."""
        g = self.grid()
        u = (np.asarray(x, dtype=np.float64) - self.pos[0] + self.half[0]) / (2 * self.half[0])
        v = (np.asarray(y, dtype=np.float64) - self.pos[1] + self.half[1]) / (2 * self.half[1])
        inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        fx, fy = np.clip(u, 0, 1) * (self.cols - 1), np.clip(v, 0, 1) * (self.rows - 1)
        x0 = np.minimum(fx.astype(np.int64), self.cols - 2)
        y0 = np.minimum(fy.astype(np.int64), self.rows - 2)
        tx, ty = fx - x0, fy - y0
        h = (g[y0, x0] * (1 - tx) * (1 - ty) + g[y0, x0 + 1] * tx * (1 - ty)
             + g[y0 + 1, x0] * (1 - tx) * ty + g[y0 + 1, x0 + 1] * tx * ty)
        return np.where(inside, h, 0.0)


@dataclass(frozen=True)
class Terrain(JsonDataclass):
    """A concrete world: a ground plane (friction given by the robot's geoms), boxes, an
    optional height field, and where the robot starts: above ``start`` (x, y), its lowest
    point just clear of the ground there, or with its root at ``start_z`` when that is set
    (the creature framework's absolute spawn height). ``friction`` scales the grip of every
    contact in this world (a drawn world of a family, :mod:`evobots.sim.terrain_family`):
    the engines apply it to the robot's geoms, which carry the contacts' friction."""

    name: str
    boxes: tuple[Box, ...] = ()
    floor_size: float = 20.0
    heightfield: Heightfield | None = None
    start: tuple[float, float] = (0.0, 0.0)
    start_z: float | None = None
    friction: float = 1.0

    def __post_init__(self) -> None:
        if not (self.friction > 0 and math.isfinite(self.friction)):
            raise ValueError(f"terrain {self.name}: friction factor {self.friction} must be > 0")

    def clearance(self, x: float = 0.0, y: float = 0.0) -> float:
        """Horizontal distance from (x, y) to the nearest box (inf when there are none)."""
        return min((b.footprint_distance(x, y) for b in self.boxes), default=math.inf)

    def ground_height(self, x: np.ndarray | float, y: np.ndarray | float, *,
                      walls: bool = True) -> np.ndarray:
        """Height (m) of the terrain's surface under world points: the height field and the
        tops of the boxes whose footprint holds the point (0 on the bare floor); without
        ``walls``, the arena's walls (boxes named ``wall...``) are not ground, as the
        height a climber reached must not count a wall it leans on."""
        xs, ys = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        h = (self.heightfield.height_at(xs, ys) if self.heightfield is not None
             else np.zeros(np.broadcast(xs, ys).shape))
        for b in self.boxes:
            if not walls and b.name.startswith("wall"):
                continue
            c, s = math.cos(b.yaw), math.sin(b.yaw)
            dx, dy = xs - b.pos[0], ys - b.pos[1]
            on = (np.abs(c * dx + s * dy) <= b.size[0]) & (np.abs(-s * dx + c * dy) <= b.size[1])
            h = np.where(on, np.maximum(h, b.top), h)
        return h


@dataclass(frozen=True)
class TerrainSpec:
    """How to build a terrain. Unused parameters of other kinds are ignored."""

    kind: TerrainKind = "flat"
    # stairs
    start: float = 1.0
    steps: int = 5
    rise: float = 0.025
    tread: float = 0.20
    top: float = 1.0
    # random boxes (room and corridor)
    size: float = 5.0
    boxes: int = 20
    box_size: tuple[float, float] = (0.1, 0.4)
    box_height: tuple[float, float] = (0.02, 0.15)
    free_radius: float = 0.75
    wall_height: float = 0.3
    # corridor and pile
    width: float = 1.0
    length: float = 6.0
    # mountain (seed 001's arena)
    arena: float = 20.0
    peak: float = 5.0
    sigma: float = 2.5
    mountain_size: float = 10.0
    resolution: float = 0.1
    rocks: int = 0
    start_xy: tuple[float, float] = (5.0, -4.0)
    start_z: float | None = None

    @property
    def random(self) -> bool:
        return self.kind in ("room", "corridor") or (self.kind == "mountain" and self.rocks > 0)

    def build(self, rng: np.random.Generator | None = None) -> Terrain:
        if self.kind == "flat":
            # Where on a plane makes no difference; how high does (the framework's
            # run_creature drops its creatures from z = 2.5 onto its plane).
            return Terrain("flat", start_z=self.start_z)
        if self.kind == "stairs":
            return Terrain("stairs", stairs_ring(self.start, self.steps, self.rise, self.tread,
                                                 self.top))
        if self.kind == "pile":
            return Terrain("pile", corridor_walls(self.width, self.length, self.wall_height)
                           + box_pile(self.length))
        if self.kind == "mountain" and not self.random:
            return self.mountain(())
        if self.kind == "framework-mountain":
            return framework_mountain_terrain(self.arena, self.start_xy, self.start_z)
        if rng is None:
            raise ValueError(f"terrain {self.kind} is random: give an rng")
        if self.kind == "mountain":
            half = self.arena / 2
            rocks = random_boxes(rng, self.rocks, (-half, half), (-half, half), self,
                                 centre=self.start_xy)
            return self.mountain(tuple(
                Box(r.pos, r.size, r.yaw, (0.5, 0.5, 0.5, 1.0), f"rock{i}")
                for i, r in enumerate(rocks)))
        if self.kind == "room":
            half = self.size / 2
            boxes = room_walls(self.size, self.wall_height) + random_boxes(
                rng, self.boxes, (-half, half), (-half, half), self)
            return Terrain("room", boxes, floor_size=max(20.0, self.size))
        # corridor
        half_w = self.width / 2
        boxes = corridor_walls(self.width, self.length, self.wall_height) + random_boxes(
            rng, self.boxes, (-0.5, self.length), (-half_w, half_w), self)
        return Terrain("corridor", boxes, floor_size=max(20.0, self.length + 2))


    def mountain(self, rocks: tuple[Box, ...]) -> Terrain:
        """The arena: walls, the mountain's height field and ``rocks``."""
        return Terrain("mountain", room_walls(self.arena, 1.0) + rocks,
                       floor_size=self.arena + 2.0,
                       heightfield=gaussian_mountain(self.peak, self.sigma, self.mountain_size,
                                                     self.resolution),
                       start=self.start_xy, start_z=self.start_z)


# --------------------------------------------------------------------------- builders
#: Metres between samples of the framework mountain's hull top.
FRAMEWORK_HULL_RESOLUTION = 0.05


def framework_mountain_terrain(arena: float, start: tuple[float, float],
                               start_z: float | None) -> Terrain:
    """The coursework's ``cw-envt.py`` arena (seed 001): walls 1 m high and 0.5 m thick
    centred on the edges of an ``arena`` m square floor, and the ``gaussian_pyramid`` mesh
    at (0, 0, -1) as PyBullet collides with it, its convex hull
    (:mod:`evobots.sim.framework_mountain`), here as that hull's top sampled every
    :data:`FRAMEWORK_HULL_RESOLUTION` m (above the floor only). PyBullet's compat mode
    loads the mesh itself; engines and measures that take a height field use this."""
    from .framework_mountain import FrameworkMountain

    m = FrameworkMountain()
    lo, hi = -m.size / 2, -m.size / 2 + (m.n - 1) * m.resolution
    n = round((hi - lo) / FRAMEWORK_HULL_RESOLUTION) + 1
    c = np.linspace(lo, hi, n)
    x, y = np.meshgrid(c, c)
    h = np.maximum(m.hull_heights(x, y), 0.0)
    half = (hi - lo) / 2
    field = Heightfield(n, n, (half, half), tuple(float(v) for v in h.ravel()),
                        pos=((lo + hi) / 2, (lo + hi) / 2))
    t, wh, a = 0.25, 0.5, arena / 2
    walls = (
        Box((0.0, a, wh), (a, t, wh), rgba=WALL_RGBA, name="wall_py"),
        Box((0.0, -a, wh), (a, t, wh), rgba=WALL_RGBA, name="wall_ny"),
        Box((a, 0.0, wh), (t, a, wh), rgba=WALL_RGBA, name="wall_px"),
        Box((-a, 0.0, wh), (t, a, wh), rgba=WALL_RGBA, name="wall_nx"),
    )
    return Terrain("framework-mountain", walls, floor_size=arena + 2.0, heightfield=field,
                   start=start, start_z=start_z)


def gaussian_mountain(peak: float, sigma: float, size: float,
                      resolution: float) -> Heightfield:
    """A Gaussian hill ``peak`` · exp(-r² / 2σ²) sampled every ``resolution`` m over a
    ``size`` square centred on the origin (zero beyond it), as seed 001's mountain."""
    n = max(2, round(size / resolution) + 1)
    c = np.linspace(-size / 2, size / 2, n)
    x, y = np.meshgrid(c, c)
    h = peak * np.exp(-(x * x + y * y) / (2 * sigma * sigma))
    return Heightfield(n, n, (size / 2, size / 2), tuple(float(v) for v in h.ravel()))

def square_ring(inner: float, outer: float, height: float, rgba: tuple[float, ...],
                name: str) -> tuple[Box, ...]:
    """Four boxes covering the square annulus between half-widths ``inner`` and ``outer``."""
    t = (outer - inner) / 2
    mid = (outer + inner) / 2
    h = height / 2
    rgba4 = (rgba[0], rgba[1], rgba[2], rgba[3])
    return (
        Box((mid, 0.0, h), (t, outer, h), rgba=rgba4, name=f"{name}_px"),
        Box((-mid, 0.0, h), (t, outer, h), rgba=rgba4, name=f"{name}_nx"),
        Box((0.0, mid, h), (inner, t, h), rgba=rgba4, name=f"{name}_py"),
        Box((0.0, -mid, h), (inner, t, h), rgba=rgba4, name=f"{name}_ny"),
    )


def stairs_ring(start: float, steps: int, rise: float, tread: float,
                top: float) -> tuple[Box, ...]:
    """Nested square rings, step k from ``start + k·tread`` outwards, ``(k+1)·rise`` high."""
    boxes: list[Box] = []
    for k in range(steps):
        inner = start + k * tread
        outer = inner + (tread if k < steps - 1 else top)
        shade = 0.9 - 0.08 * k
        rgba = (STEP_RGBA[0] * shade, STEP_RGBA[1] * shade, STEP_RGBA[2] * shade, 1.0)
        boxes += square_ring(inner, outer, (k + 1) * rise, rgba, f"step{k}")
    return tuple(boxes)


def room_walls(size: float, height: float, thickness: float = 0.05) -> tuple[Box, ...]:
    half = size / 2 + thickness
    return square_ring(size / 2, half, height, WALL_RGBA, "wall")


def corridor_walls(width: float, length: float, height: float,
                   thickness: float = 0.05) -> tuple[Box, ...]:
    """Side walls from x = -0.5 to ``length``, plus end walls behind the start and at the end."""
    half_w = width / 2
    cx, hx = (length - 0.5) / 2, (length + 0.5) / 2
    h = height / 2
    return (
        Box((cx, half_w + thickness, h), (hx, thickness, h), rgba=WALL_RGBA, name="wall_left"),
        Box((cx, -half_w - thickness, h), (hx, thickness, h), rgba=WALL_RGBA, name="wall_right"),
        Box((-0.5 - thickness, 0.0, h), (thickness, half_w, h), rgba=WALL_RGBA, name="wall_back"),
        Box((length + thickness, 0.0, h), (thickness, half_w, h), rgba=WALL_RGBA,
            name="wall_end"),
    )


def box_pile(length: float) -> tuple[Box, ...]:
    """A hand-designed climb at the corridor's end: a ramp of ever higher slabs, 3 cm per
    step, with a skewed block and a loose crate on top to make footing uneven."""
    x0 = length - 1.6
    slabs = [Box((x0 + 0.15 + 0.3 * i, 0.0, 0.015 * (i + 1)), (0.15, 0.45, 0.015 * (i + 1)),
                 rgba=BOX_RGBA, name=f"pile_slab{i}") for i in range(5)]
    extras = [
        Box((x0 + 0.45, 0.25, 0.075), (0.12, 0.1, 0.015), yaw=0.4, name="pile_skew"),
        Box((x0 + 1.35, -0.2, 0.2), (0.1, 0.1, 0.05), yaw=0.2, name="pile_crate"),
    ]
    return tuple(slabs + extras)


def random_boxes(rng: np.random.Generator, n: int, xr: tuple[float, float],
                 yr: tuple[float, float], spec: TerrainSpec,
                 centre: tuple[float, float] = (0.0, 0.0)) -> tuple[Box, ...]:
    """``n`` boxes with random size, height and yaw, fully inside the x/y ranges and clear of
    a ``free_radius`` circle around the start ``centre``. Draws a fixed number of values per
    box so the layout is a pure function of the RNG state."""
    boxes: list[Box] = []
    lo, hi = spec.box_size
    hlo, hhi = spec.box_height
    for i in range(n):
        for _ in range(100):
            sx, sy = rng.uniform(lo, hi, 2) / 2
            hz = rng.uniform(hlo, hhi) / 2
            yaw = rng.uniform(0, math.pi)
            reach = math.hypot(sx, sy)
            x = rng.uniform(xr[0] + reach, xr[1] - reach)
            y = rng.uniform(yr[0] + reach, yr[1] - reach) if yr[1] - yr[0] > 2 * reach else 0.0
            b = Box((float(x), float(y), float(hz)), (float(sx), float(sy), float(hz)),
                    float(yaw), BOX_RGBA, f"box{i}")
            if b.footprint_distance(*centre) >= spec.free_radius:
                boxes.append(b)
                break
    return tuple(boxes)
