"""MAP-Elites and CMA-ME on pyribs: a map of the best genome found in every cell of a
behaviour space, behind the ask/tell contract.

pyribs (``ribs``) supplies the archive (a CVT of about ``cells`` regions, or a grid) and the
emitters; this module only drives them as ribs's own scheduler does (every emitter asks, the
archive takes the batch, every emitter is told its part) and keeps their state as data:

- ``map-elites`` (Mouret and Clune 2015): Gaussian or iso-line (Vassiliades and Mouret
  2018) emitters perturbing elites drawn from the archive, over genes with bounds; over
  any other genome (CGP graphs, creature DNA) a ``variation`` emitter that mutates elites
  with the genome space's own operators;
- ``cma-me`` (Fontaine et al. 2020): CMA-ES emitters ranked by improvement of the archive,
  restarting from a random elite when an emitter stops improving it.

Real genes are searched in the unit cube (each gene mapped from its bounds to [0, 1], as
CMA-ES here does), so one ``sigma`` suits genes of any scale. An individual whose fitness
or measures are not finite (NaN measured nothing) enters no cell, and ranks last in its
emitter. Every individual's origin (generation, index) is kept with it, so each elite can
be re-simulated with its own evaluation key.

The archive and the emitters are checkpointed attribute by attribute
(:mod:`evobots.algorithms.object_state`), never pickled; a CVT's centroids are computed once
(k-means, seeded from the run) and saved with them, and the library's version is checked on
resume, since another version's attributes would not mean the same.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from ..errors import UserError
from ..genomes import GenomeSpace
from .base import Optimizer, OptimizerSettings, as_is
from .object_state import restore, snapshot

#: The extra per-elite fields the archive keeps: where each elite was measured (its
#: evaluation key's generation and index) and its labels, as bits.
ELITE_FIELDS = {"origin_generation": ((), np.int64), "origin_index": ((), np.int64),
                "labels": ((), np.int64)}


class MapElitesSettings(OptimizerSettings):
    """The archive and emitter keys; ``population`` is the batch of one generation, shared
    out among the ``emitters``."""

    population: int = Field(100, ge=1, le=1_000_000)
    generations: int = Field(100, ge=1, le=100_000_000)
    #: "cvt": a centroidal Voronoi tessellation of ``cells`` regions (the choice for more
    #: than two or three measure dimensions); "grid": ``grid`` cells along each dimension.
    archive: Literal["cvt", "grid"] = "cvt"
    cells: int = Field(1000, ge=1, le=10_000_000)
    #: Cells along each measure dimension of a grid (unset: about ``cells`` in all).
    grid: list[int] | None = None
    #: Each measure dimension's [low, high] (unset: the environment's own ranges).
    ranges: list[tuple[float, float]] | None = None
    #: Points k-means clusters into a CVT's centroids.
    cvt_samples: int = Field(20_000, ge=1, le=10_000_000)
    #: "auto": Gaussian over genes with bounds, otherwise the genome's own variation.
    emitter: Literal["auto", "gaussian", "iso-line", "variation"] = "auto"
    emitters: int = Field(4, ge=1, le=1000)
    #: The Gaussian step (iso-line: the isotropic one), as a fraction of each gene's range.
    sigma: float = Field(0.05, gt=0.0, le=10.0, allow_inf_nan=False)
    #: The iso-line emitter's step along the line between two elites.
    line_sigma: float = Field(0.2, ge=0.0, le=10.0, allow_inf_nan=False)
    #: The variation emitter's per-gene mutation rate (its genome space's operators).
    variation_rate: float = Field(0.05, gt=0.0, le=1.0, allow_inf_nan=False)
    #: Subtracted from every elite's fitness in the QD-score (fitness below it counts less
    #: than an empty cell).
    qd_offset: float = Field(0.0, allow_inf_nan=False)

    @field_validator("ranges")
    @classmethod
    def _ordered(cls, v: list[tuple[float, float]] | None) -> list[tuple[float, float]] | None:
        for i, (lo, hi) in enumerate(v or []):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"optimizer.ranges[{i}] = [{lo:g}, {hi:g}]: must be "
                                 "finite [low, high] with low < high")
        return v


class CMAMESettings(MapElitesSettings):
    """CMA-ME's keys: ``emitters`` CMA-ES searches of ``population / emitters`` each."""

    population: int = Field(60, ge=2, le=1_000_000)
    emitters: int = Field(5, ge=1, le=1000)
    #: Each CMA-ES emitter's initial step, as a fraction of each gene's range.
    sigma: float = Field(0.1, gt=0.0, le=10.0, allow_inf_nan=False)
    #: "imp": rank by improvement of the archive (CMA-ME); "2imp": new cells first.
    ranker: Literal["imp", "2imp"] = "imp"


def batch_sizes(total: int, parts: int) -> list[int]:
    """``total`` shared out as evenly as it goes among ``parts`` (the first get one more)."""
    base, extra = divmod(total, parts)
    return [base + (i < extra) for i in range(parts)]


class MapElites(Optimizer):
    """MAP-Elites over a pyribs archive, with Gaussian, iso-line or variation emitters."""

    Settings: ClassVar[type[OptimizerSettings]] = MapElitesSettings
    s: MapElitesSettings
    needs_measures = True
    history_columns = ("coverage", "qd_score", "archive_size")
    state_fields = {"qd_state": as_is}

    def __init__(self, space: GenomeSpace, settings: MapElitesSettings,
                 rng: np.random.Generator, *, reevaluate: bool = False,
                 initial: np.ndarray | None = None,
                 measure_space: tuple[list[str], np.ndarray],
                 label_names: tuple[str, ...] = ()) -> None:
        super().__init__(space, settings, rng, reevaluate=reevaluate, initial=initial)
        #: The environment's labels, which each elite keeps as bits (cheats on the map).
        self.label_names = tuple(label_names)
        if reevaluate:
            raise UserError(f"optimizer.kind = {self.registered_name!r} keeps each elite's "
                            "fitness as measured, and this environment changes it between "
                            "generations (a moving light): make it static (light.mode = "
                            "'fixed' or 'all')")
        if settings.emitters > settings.population:
            raise UserError(f"optimizer.emitters = {settings.emitters}: more emitters than "
                            f"optimizer.population = {settings.population} genomes a "
                            "generation")
        self.measure_names, ranges = measure_space
        if settings.ranges is not None:
            if len(settings.ranges) != len(self.measure_names):
                raise UserError(f"optimizer.ranges: {len(settings.ranges)} ranges for "
                                f"{len(self.measure_names)} measure dimensions "
                                f"({', '.join(self.measure_names)})")
            ranges = np.array(settings.ranges, dtype=np.float64)
        self.ranges = ranges
        self.kind = self._emitter_kind()
        bounds = space.real_bounds()
        if self.kind == "variation":
            self.lo = self.hi = self.span = None
        else:
            if bounds is None:
                raise UserError(f"optimizer.emitter = {self.kind!r} needs real genes with "
                                f"bounds; {type(space).__name__} has none (use 'variation')")
            self.lo, self.hi = (np.asarray(b, dtype=np.float64) for b in bounds)
            self.span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        self.sizes = batch_sizes(settings.population, settings.emitters)
        self._archive: Any = None
        self._emitters: list[Any] = []

    def _emitter_kind(self) -> str:
        kind = self.s.emitter
        if kind == "auto":
            return "gaussian" if self.space.real_bounds() is not None else "variation"
        return kind

    # ------------------------------------------------------------------ genomes <-> solutions
    def genomes(self, solutions: np.ndarray) -> np.ndarray:
        """The genomes of archive solutions (unit-cube points for real genes, clipped into
        the cube: a CMA-ES emitter searches without bounds)."""
        if self.lo is None:
            return np.asarray(solutions).astype(self.space.dtype)
        return np.clip(self.lo + np.asarray(solutions) * self.span, self.lo, self.hi)

    def solutions(self, genomes: np.ndarray) -> np.ndarray:
        """The archive solutions of genomes (the inverse of :meth:`genomes`)."""
        if self.lo is None or self.span is None:
            return np.asarray(genomes, dtype=np.float64)
        return np.clip((np.asarray(genomes, dtype=np.float64) - self.lo) / self.span, 0, 1)

    # ------------------------------------------------------------------ the library's objects
    def _seed(self) -> int:
        return int(self.rng.integers(2**63))

    def _build(self, centroids: np.ndarray | None = None) -> None:
        """The archive and emitters as the settings make them (``centroids``: a CVT's, as
        saved; else computed from this run's stream)."""
        from ribs.archives import CVTArchive, GridArchive, k_means_centroids

        s, dim = self.s, self.space.width
        ranges = [(float(lo), float(hi)) for lo, hi in self.ranges]
        seed = self._seed()
        common: dict[str, Any] = {"solution_dim": dim, "ranges": ranges, "seed": seed,
                                  "qd_score_offset": s.qd_offset, "dtype": np.float64,
                                  "extra_fields": ELITE_FIELDS}
        if s.archive == "grid":
            grid = s.grid or [max(1, round(s.cells ** (1 / len(ranges))))] * len(ranges)
            if len(grid) != len(ranges):
                raise UserError(f"optimizer.grid: {len(grid)} sizes for {len(ranges)} "
                                "measure dimensions")
            self._archive = GridArchive(dims=grid, **common)
        else:
            if centroids is None:
                centroids, _ = k_means_centroids(centroids=s.cells, ranges=ranges,
                                                 samples=s.cvt_samples, seed=seed % 2**32)
            self._archive = CVTArchive(centroids=np.asarray(centroids, dtype=np.float64),
                                       **common)
        self._emitters = self._make_emitters()

    def _initial_solutions(self) -> list[np.ndarray]:
        """Generation 0 (the environment's, or random), shared out among the emitters."""
        init = self.initial
        if init is None or len(init) < self.s.population:
            init = self.space.sample(self.rng, self.s.population)
        sols = self.solutions(init[: self.s.population])
        return np.split(sols, np.cumsum(self.sizes)[:-1])

    def _make_emitters(self) -> list[Any]:
        from ribs.emitters import GaussianEmitter, IsoLineEmitter

        s, parts = self.s, self._initial_solutions()
        if self.kind == "variation":
            return [VariationEmitter(self._archive, self.space, part, n, s.variation_rate,
                                     self._seed())
                    for part, n in zip(parts, self.sizes, strict=True)]
        unit = [(0.0, 1.0)] * self.space.width
        if self.kind == "iso-line":
            return [IsoLineEmitter(self._archive, iso_sigma=s.sigma, line_sigma=s.line_sigma,
                                   initial_solutions=part, bounds=unit, batch_size=n,
                                   seed=self._seed())
                    for part, n in zip(parts, self.sizes, strict=True)]
        return [GaussianEmitter(self._archive, sigma=s.sigma, initial_solutions=part,
                                bounds=unit, batch_size=n, seed=self._seed())
                for part, n in zip(parts, self.sizes, strict=True)]

    @property
    def archive(self) -> Any:
        """The pyribs archive (built at the first ask)."""
        if self._archive is None:
            self._build()
        return self._archive

    @property
    def qd_state(self) -> dict[str, Any] | None:
        """The archive and the emitters as data (see :mod:`evobots.algorithms.object_state`)."""
        if self._archive is None:
            return None
        import ribs

        skip = {id(self._archive), id(self.rng), id(self.space)}
        return {"ribs": ribs.__version__, "centroids": getattr(self._archive, "centroids", None),
                "archive": snapshot(self._archive, {id(self.rng), id(self.space)}),
                "emitters": [snapshot(e, skip) for e in self._emitters]}

    @qd_state.setter
    def qd_state(self, state: dict[str, Any] | None) -> None:
        if state is None:
            self._archive, self._emitters = None, []
            return
        import ribs

        if state["ribs"] != ribs.__version__:
            raise ValueError(f"written with ribs {state['ribs']}, and this install has "
                             f"{ribs.__version__}: install that version to resume")
        if len(state["emitters"]) != len(self.sizes):
            raise ValueError("another number of emitters")
        rng = self.rng.bit_generator.state  # building draws seeds: put the stream back
        self._build(state.get("centroids"))
        self.rng.bit_generator.state = rng
        restore(self._archive, state["archive"], "archive")
        for i, (e, snap) in enumerate(zip(self._emitters, state["emitters"], strict=True)):
            restore(e, snap, f"emitters[{i}]")

    # ------------------------------------------------------------------ ask / tell
    def _ask(self) -> dict[str, Any]:
        if self._archive is None:
            self._build()
        points = np.concatenate([e.ask() for e in self._emitters])
        # The archive keeps the emitters' points, from which each elite's genome is made
        # again exactly as it was evaluated.
        return {"asked": self.genomes(points), "points": points}

    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        assert self.measures is not None
        measures = self.measures
        if measures.shape[1] != len(self.ranges):
            raise ValueError(f"{measures.shape[1]} measures told, the map has "
                             f"{len(self.ranges)} dimensions")
        solutions = np.asarray(proposal["points"], dtype=np.float64)
        n = len(fitness)
        ok = np.isfinite(fitness) & np.isfinite(measures).all(axis=1)
        data = {"solution": solutions, "objective": fitness, "measures": measures,
                "origin_generation": np.full(n, self.generation, dtype=np.int64),
                "origin_index": np.arange(n, dtype=np.int64),
                "labels": (np.zeros(n, dtype=np.int64) if self.labels is None
                           else self.labels)}
        status = np.zeros(n, dtype=np.int32)
        value = np.zeros(n)
        if ok.any():
            info = self._archive.add(**{k: v[ok] for k, v in data.items()})
            status[ok], value[ok] = info["status"], info["value"]
        # What took no cell ranks below everything that did (and is told finite numbers).
        low = float(value[ok].min()) - 1.0 if ok.any() else 0.0
        value[~ok] = low
        data["objective"] = np.where(ok, fitness, low)
        data["measures"] = np.where(ok[:, None], measures, self.ranges[:, 0])
        start = 0
        for e, size in zip(self._emitters, self.sizes, strict=True):
            part = slice(start, start + size)
            e.tell(**{k: v[part] for k, v in data.items()},
                   add_info={"status": status[part], "value": value[part]})
            start += size

    def metrics(self) -> dict[str, float]:
        stats = self.archive.stats
        return {"coverage": round(float(stats.coverage), 12),
                "qd_score": float(stats.qd_score),
                "archive_size": int(stats.num_elites)}

    # ------------------------------------------------------------------ the map as data
    def elites(self) -> dict[str, np.ndarray]:
        """Every elite as arrays, best first: ``genome``, ``fitness``, ``measures``,
        ``cell`` (its index in the archive), ``generation`` and ``index`` (where it was
        measured) and ``labels`` (bits of :attr:`label_names`)."""
        data = self.archive.data()
        order = np.argsort(-data["objective"], kind="stable")
        return {"genome": self.genomes(data["solution"][order]),
                "fitness": np.asarray(data["objective"][order], dtype=np.float64),
                "measures": np.asarray(data["measures"][order], dtype=np.float64),
                "cell": np.asarray(data["index"][order], dtype=np.int64),
                "generation": np.asarray(data["origin_generation"][order], dtype=np.int64),
                "index": np.asarray(data["origin_index"][order], dtype=np.int64),
                "labels": np.asarray(data["labels"][order], dtype=np.int64)}


    def archive_data(self) -> dict[str, np.ndarray]:
        """:meth:`elites` and what the map is: ``measure_names``, ``ranges``, ``kind``
        ("cvt" or "grid"), ``cells`` (how many in all) and ``centroids`` (a CVT's) or
        ``grid`` (a grid's cells along each dimension). Plain arrays: ``np.load`` reads
        them with ``allow_pickle=False``."""
        archive = self.archive
        out = self.elites()
        out["measure_names"] = np.array(self.measure_names, dtype=str)
        # Each elite's labels as a (elites, labels) table of booleans, and their names.
        bits = out.pop("labels")
        out["label_names"] = np.array(self.label_names, dtype=str)
        out["labels"] = ((bits[:, None] >> np.arange(len(self.label_names))) & 1).astype(bool)
        out["ranges"] = np.asarray(self.ranges, dtype=np.float64)
        out["kind"] = np.array(self.s.archive)
        out["cells"] = np.array(int(archive.cells))
        if self.s.archive == "cvt":
            out["centroids"] = np.asarray(archive.centroids, dtype=np.float64)
        else:
            out["grid"] = np.asarray(archive.dims, dtype=np.int64)
        return out


class CMAME(MapElites):
    """CMA-ME: CMA-ES emitters ranked by how much they improve the archive."""

    Settings: ClassVar[type[OptimizerSettings]] = CMAMESettings
    s: CMAMESettings

    def _emitter_kind(self) -> str:
        return "cma-es"

    def _make_emitters(self) -> list[Any]:
        from ribs.emitters import EvolutionStrategyEmitter

        s = self.s
        starts = self._initial_solutions()
        # No bounds: the library's CMA-ES resamples a point outside them until one falls
        # inside, which never ends once its mean sits on a bound; the genome is clipped.
        return [EvolutionStrategyEmitter(self._archive, x0=part[0], sigma0=s.sigma,
                                         ranker=s.ranker, selection_rule="filter",
                                         restart_rule="no_improvement", batch_size=n,
                                         seed=self._seed())
                for part, n in zip(starts, self.sizes, strict=True)]


class VariationEmitter:
    """A pyribs emitter whose children are elites mutated by the genome space's own
    operators (its :meth:`~evobots.genomes.GenomeSpace.mutate_rate` and ``vary``), so
    any genome (a CGP graph, creature DNA) can fill a map. Its first batch is its share of
    generation 0."""

    def __init__(self, archive: Any, space: GenomeSpace, initial: np.ndarray,
                 batch_size: int, rate: float, seed: int) -> None:
        self._archive = archive
        self._space = space
        self._initial = np.asarray(initial, dtype=np.float64)
        self._batch_size = batch_size
        self._rate = rate
        self._rng = np.random.default_rng(seed)

    @property
    def archive(self) -> Any:
        return self._archive

    def ask(self) -> np.ndarray:
        if self._archive.empty:
            return self._initial.copy()
        parents = self._archive.sample_elites(self._batch_size)["solution"]
        space = self._space
        kids = space.mutate_rate(self._rng, parents.astype(space.dtype), self._rate)
        return np.asarray(space.vary(self._rng, kids), dtype=np.float64)

    def tell(self, solution: np.ndarray, objective: np.ndarray, measures: np.ndarray,
             add_info: dict[str, np.ndarray], **fields: Any) -> None:
        """Nothing to learn: the archive holds the elites it draws from."""
