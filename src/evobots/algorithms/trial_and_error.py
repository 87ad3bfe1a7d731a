"""Intelligent Trial and Error (Cully, Clune, Tarapore and Mouret 2015, their M-BOA): which
elite of a map to try next on a changed robot, and when to stop.

The map is the prior: every elite's point in measure space (scaled to the unit cube) and the
fitness it had on the intact robot. A Gaussian process (scikit-learn's, Matérn 5/2 kernel of
length scale ``length_scale``, fixed: no fitting, as in the paper) models how far each trial
fell from that prior, so one bad trial lowers the expectation of every elite that behaves
like it. The next trial is the untried elite of highest upper confidence bound (mean + kappa
x standard deviation); the search stops when the best trial reaches ``alpha`` of the highest
upper bound left among the untried elites, or after ``trials``. Fitness is scaled by the
map's best so that the kernel's unit variance means the same on any fitness scale.

It knows points and numbers, nothing of robots: each trial's fitness comes from the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class TrialSettings:
    """The paper's values: kappa 0.05, alpha 0.9, length scale 0.4, small noise."""

    trials: int = 20
    alpha: float = 0.9
    kappa: float = 0.05
    length_scale: float = 0.4
    noise: float = 1e-3


@dataclass
class IntelligentTrialAndError:
    """Ask which elite to try (its row), tell what it scored, until :meth:`stop_reason`."""

    points: np.ndarray  # (n, d) in [0, 1]
    prior: np.ndarray  # (n,) fitness on the intact robot
    settings: TrialSettings = field(default_factory=TrialSettings)
    tried: list[int] = field(default_factory=list)
    values: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=np.float64)
        self.prior = np.asarray(self.prior, dtype=np.float64)
        if len(self.points) != len(self.prior) or not len(self.prior):
            raise ValueError("one prior fitness per point, and at least one point")
        top = float(np.max(np.abs(self.prior)))
        self.scale = top if top > 0 else 1.0
        #: The posterior of the trials so far (how many, mean, std): ask, stop_reason and
        #: a caller's prediction all read it, and the GP is fitted once per trial.
        self._posterior: tuple[int, np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ the model
    def posterior(self) -> tuple[np.ndarray, np.ndarray]:
        """Every elite's expected fitness and its standard deviation, in fitness units."""
        if self._posterior is None or self._posterior[0] != len(self.tried):
            self._posterior = (len(self.tried), *self._fit())
        return self._posterior[1].copy(), self._posterior[2].copy()

    def _fit(self) -> tuple[np.ndarray, np.ndarray]:
        mean = self.prior / self.scale
        std = np.ones(len(mean))
        if self.tried:
            from sklearn.gaussian_process import GaussianProcessRegressor
            from sklearn.gaussian_process.kernels import Matern

            s = self.settings
            gp = GaussianProcessRegressor(
                Matern(length_scale=s.length_scale, length_scale_bounds="fixed", nu=2.5),
                alpha=s.noise, optimizer=None, normalize_y=False)
            x = self.points[self.tried]
            gp.fit(x, np.asarray(self.values) / self.scale - mean[self.tried])
            residual, std = gp.predict(self.points, return_std=True)
            mean = mean + residual
        return mean * self.scale, std * self.scale

    def upper_bounds(self) -> np.ndarray:
        mean, std = self.posterior()
        return mean + self.settings.kappa * std

    # ------------------------------------------------------------------ ask / tell
    def ask(self) -> int:
        """The row of the untried elite with the highest upper confidence bound (the first
        of ties)."""
        ucb = self.upper_bounds()
        ucb[self.tried] = -np.inf
        return int(np.argmax(ucb))

    def tell(self, row: int, value: float) -> None:
        if row in self.tried:
            raise ValueError(f"elite row {row} was tried already")
        self.tried.append(int(row))
        self.values.append(float(value) if np.isfinite(value) else float(np.min(self.prior)))

    def best(self) -> tuple[int, float]:
        """The best trial so far: its row and fitness."""
        k = int(np.argmax(self.values))
        return self.tried[k], self.values[k]

    def stop_reason(self) -> str | None:
        """"alpha" once the best trial reaches alpha of the highest upper bound among the
        untried elites, "trials" at the limit, "map" when every elite was tried; else None."""
        if not self.tried:
            return None
        if len(self.tried) >= len(self.prior):
            return "map"
        ucb = self.upper_bounds()
        ucb[self.tried] = -np.inf
        if self.best()[1] >= self.settings.alpha * float(ucb.max()):
            return "alpha"
        if len(self.tried) >= self.settings.trials:
            return "trials"
        return None
