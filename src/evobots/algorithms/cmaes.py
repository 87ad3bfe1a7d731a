"""CMA-ES over bounded real genes, on the ``cmaes`` library, with optional IPOP restarts.

The search runs in the unit cube: each gene is mapped from its bounds ``[low, high]`` to
``[0, 1]``, so one ``sigma`` (a fraction of every gene's range) suits genes of any scale,
and the library's bounds handling (resample up to ``max_resampling`` times, then clip)
keeps every genome inside them. Fitness is maximised; the library minimises, so it is told
``-fitness``, with NaN and -inf fitness worse and +inf better than every finite value.

With ``restarts`` > 0, a search that the library's own termination tests stop
(``should_stop``: flat fitness, a tiny or diverging step, a degenerate covariance) starts
again from a new random mean with ``population`` multiplied by ``population_factor`` (Auger
and Hansen's IPOP-CMA-ES, 2005); the run's ``generations`` and stopping rules span all
restarts. A restart is centred on another genome of the environment's generation 0 when
it seeds one (anywhere in the bounds otherwise). ``stall`` > 0 also restarts a search
whose best has not risen by ``stall_tolerance`` (relative) in that many generations: the
library's tests wait for a search to converge, which on a plateau of a noise-free but
deceptive fitness (a pendulum that never learns to swing up from below) takes far longer
than the budget, while its best stopped moving long before (pycma's ``tolstagnation`` in
spirit).

With ``covariance = "diagonal"`` the search keeps only the covariance's diagonal (Ros and
Hansen's separable CMA-ES, 2008): sampling and updating cost O(n) a sample instead of
O(n²) (and an O(n³) eigendecomposition), and its learning rates are n times larger, so it
adapts in far fewer generations, at the price of ignoring correlations between genes. For
hundreds of genes (a linear policy for Ant's 105 observations and 8 joints has 848) that is
the only CMA-ES whose own cost stays below the episodes'.

Why ``cmaes`` (CyberAgent's, Optuna's CMA sampler) rather than ``cma`` (pycma): its whole
state is a few dozen numpy arrays and numbers, which a checkpoint stores as data and
reads back exactly, and it draws from a ``numpy.random.RandomState`` that wraps our own
bit generator; pycma's state is an object graph of options, boundary and noise handlers
that only pickling saves.
"""

from __future__ import annotations

from typing import Any, Literal

import cmaes
import numpy as np
from pydantic import Field

from ..errors import UserError
from ..genomes import GenomeSpace
from .base import Optimizer, OptimizerSettings, as_is


class CMAESSettings(OptimizerSettings):
    """The CMA-ES keys; ``population`` is λ, the samples per generation (of the first
    search, with restarts)."""

    population: int = Field(16, ge=2, le=1_000_000)
    generations: int = Field(200, ge=1, le=100_000_000)
    #: The initial step, as a fraction of each gene's range.
    sigma: float = Field(0.3, gt=0.0, le=10.0, allow_inf_nan=False)
    #: IPOP restarts after the library's termination tests fire (0: stop then).
    restarts: int = Field(0, ge=0, le=1000)
    #: Each restart's population is the last one's times this.
    population_factor: float = Field(2.0, ge=1.0, le=10.0, allow_inf_nan=False)
    #: Samples drawn per genome before one outside the bounds is clipped into them.
    max_resampling: int = Field(100, ge=1, le=100_000)
    #: Also restart a search whose best has not risen by ``stall_tolerance`` (a fraction of
    #: its magnitude, at least 1 of it) in this many generations (0: never).
    stall: int = Field(0, ge=0, le=100_000_000)
    stall_tolerance: float = Field(1e-3, ge=0.0, le=1.0, allow_inf_nan=False)
    #: "full" (CMA-ES) or "diagonal" (separable CMA-ES: for hundreds of genes).
    covariance: Literal["full", "diagonal"] = "full"


def real_bounds(space: GenomeSpace) -> tuple[np.ndarray, np.ndarray]:
    """The genes' (low, high) bounds, or a one-line UserError saying the space has none."""
    bounds = space.real_bounds()
    if bounds is None:
        raise UserError(f"optimizer.kind = 'cma-es' needs fixed-length real genes with "
                        f"bounds; {type(space).__name__} has none")
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    return lo, hi


class CMAES(Optimizer):
    """Ask/tell CMA-ES (and IPOP-CMA-ES) over a space with :meth:`GenomeSpace.real_bounds`."""

    Settings = CMAESSettings
    s: CMAESSettings
    state_fields = {"cma_state": as_is, "restart": int, "search_mark": as_is,
                    "search_stall": int}

    def __init__(self, space: GenomeSpace, settings: CMAESSettings, rng: np.random.Generator,
                 *, reevaluate: bool = False, initial: np.ndarray | None = None) -> None:
        super().__init__(space, settings, rng, reevaluate=reevaluate, initial=initial)
        self.lo, self.hi = real_bounds(space)
        self.span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        #: How many restarts have begun.
        self.restart = 0
        #: The current search's best when it last rose by the tolerance (None: no
        #: generation yet), and the generations since.
        self.search_mark: float | None = None
        self.search_stall = 0
        self._cma: cmaes.CMA | cmaes.SepCMA | None = None

    # ------------------------------------------------------------------ the library's object
    @property
    def _library_class(self) -> type[cmaes.CMA] | type[cmaes.SepCMA]:
        return cmaes.SepCMA if self.s.covariance == "diagonal" else cmaes.CMA

    def _new_search(self, mean: np.ndarray) -> cmaes.CMA | cmaes.SepCMA:
        n = mean.size
        lam = int(round(self.s.population * self.s.population_factor ** self.restart))
        cma = self._library_class(mean=mean, sigma=self.s.sigma,
                                  bounds=np.tile([0.0, 1.0], (n, 1)),
                                  n_max_resampling=self.s.max_resampling, population_size=lam)
        cma._rng = np.random.RandomState(self.rng.bit_generator)  # our stream, not its own
        return cma

    @property
    def cma_state(self) -> dict[str, Any] | None:
        """The library's search as data: its attributes as they are (not as it pickles
        them: that keeps half of a covariance that is symmetric only to rounding), without
        its generator, which is ours."""
        if self._cma is None:
            return None
        state = {k: v for k, v in vars(self._cma).items() if k != "_rng"}
        # The legacy generator keeps the second of each pair of normal draws for the next
        # call: part of the stream's state, though not of the bit generator's.
        rs = self._cma._rng.get_state(legacy=False)
        state["_rng_gauss"] = [int(rs["has_gauss"]), float(rs["gauss"])]
        return state

    @cma_state.setter
    def cma_state(self, state: dict[str, Any] | None) -> None:
        if state is None:
            self._cma = None
            return
        state = dict(state)
        has_gauss, gauss = state.pop("_rng_gauss")
        cma = object.__new__(self._library_class)  # filled in from the data, not built
        vars(cma).update(state)
        cma._rng = np.random.RandomState(self.rng.bit_generator)
        rs = cma._rng.get_state(legacy=False)
        rs["has_gauss"], rs["gauss"] = int(has_gauss), float(gauss)
        cma._rng.set_state(rs)
        self._cma = cma

    def _unit(self, genomes: np.ndarray) -> np.ndarray:
        return np.clip((genomes - self.lo) / self.span, 0.0, 1.0)

    # ------------------------------------------------------------------ ask / tell
    def _ask(self) -> np.ndarray:
        if self._cma is None:
            # The first search is centred on the environment's generation 0 (its first
            # genome: a linear policy's zero start); restart k on its genome k, a draw from
            # the same distribution (a policy near zero, not a uniform one whose weights
            # saturate every unit). Without one, anywhere in the bounds (IPOP's own rule).
            init = self.initial
            mean = (self._unit(init[self.restart % len(init)])
                    if init is not None and len(init) else self.rng.random(self.lo.size))
            self._cma = self._new_search(mean)
        cma = self._cma
        unit = np.stack([cma.ask() for _ in range(cma.population_size)])
        return np.clip(self.lo + unit * self.span, self.lo, self.hi)

    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        assert self._cma is not None
        unit = self._unit(proposal["asked"])
        self._cma.tell(list(zip(unit, _loss(fitness).tolist(), strict=True)))
        if self.restart < self.s.restarts and (self._cma.should_stop() or self._stalled(
                fitness)):
            self.restart += 1
            self._cma = None  # the next ask starts the next, larger search
            self.search_mark, self.search_stall = None, 0

    def _stalled(self, fitness: np.ndarray) -> bool:
        """Whether the search's best has not risen by the tolerance in ``stall``
        generations (counting this one)."""
        finite = fitness[np.isfinite(fitness)]
        if not self.s.stall or not finite.size:
            return False
        best = float(finite.max())
        mark = self.search_mark
        if mark is None or best > mark + self.s.stall_tolerance * max(1.0, abs(mark)):
            self.search_mark, self.search_stall = best, 0
            return False
        self.search_stall += 1
        return self.search_stall >= self.s.stall

    def load_state(self, state: dict[str, Any]) -> None:
        # Checkpoints written before ``stall`` existed have no stall bookkeeping.
        super().load_state({"search_mark": None, "search_stall": 0, **state})

    def _stop_reason(self) -> str | None:
        if self._cma is not None and self._cma.should_stop():
            return "converged"
        return None


def _loss(fitness: np.ndarray) -> np.ndarray:
    """``-fitness`` for a minimiser, every value finite: NaN and -inf fitness just worse
    than the worst finite one, +inf just better than the best (CMA-ES uses ranks, and the
    library's flat-fitness test the spread of finite values)."""
    loss = -fitness
    ok = np.isfinite(loss)
    low, high = (loss[ok].min(), loss[ok].max()) if ok.any() else (0.0, 0.0)
    pad = max(1.0, high - low)
    return np.where(ok, loss, np.where(loss == -np.inf, low - pad, high + pad))

