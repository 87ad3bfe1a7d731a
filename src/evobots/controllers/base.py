"""The controller interface: ``(time, sensor vector) -> joint targets in [-1, 1]``.

A controller object holds a *batch* of ``n`` controllers, one per individual, so that a whole
population is computed with one numpy call per control step: ``sensors`` is ``(n, S)`` and the
result ``(n, J)``. Targets are fractions of each joint's range (-1 = lower limit, +1 = upper,
0 = middle); the physics backend maps them onto the joints and the servos clamp them.

A controller that reads no sensors (``reads_sensors = False``) is open-loop: it returns its
whole target sequence from :meth:`Controller.open_loop`, which lets the backend simulate the
batch in C from start to end. Closed-loop controllers are called every control step with the
processed readings of :class:`evobots.sim.sensors.SensorLayout` (never the anti-cheat sensor).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np


class Controller(ABC):
    """A batch of ``n`` controllers with ``n_outputs`` joint targets each."""

    reads_sensors: bool = True

    @property
    @abstractmethod
    def n(self) -> int:
        """Batch size (individuals)."""

    @property
    @abstractmethod
    def n_outputs(self) -> int:
        """Joint targets per individual."""

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless controllers need none
        """Forget any internal state before a new episode."""

    @abstractmethod
    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        """Targets ``(n, n_outputs)`` in [-1, 1] at time ``t`` (s) from ``sensors (n, S)``."""

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        """The targets ``(n, len(times), n_outputs)`` at ``times``, if they do not depend on
        sensors; None otherwise."""
        return None

    @abstractmethod
    def take(self, rows: np.ndarray) -> Controller:
        """The controllers of the given rows, as a batch of their own."""


class Constant(Controller):
    """Fixed targets (useful as a baseline and for tests): ``targets (n, J)``."""

    reads_sensors = False

    def __init__(self, targets: np.ndarray) -> None:
        self.targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))

    @property
    def n(self) -> int:
        return len(self.targets)

    @property
    def n_outputs(self) -> int:
        return int(self.targets.shape[1])

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        return self.targets.copy()

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        return np.repeat(self.targets[:, None, :], len(times), axis=1)

    def take(self, rows: np.ndarray) -> Constant:
        return type(self)(self.targets[rows])


class Schedule(Controller):
    """A hand-written target sequence shared by the batch: ``fn(t) -> (J,)`` targets."""

    reads_sensors = False

    def __init__(self, fn: Callable[[float], object], n_outputs: int, n: int = 1) -> None:
        self.fn = fn
        self._n, self._j = n, n_outputs

    @property
    def n(self) -> int:
        return self._n

    @property
    def n_outputs(self) -> int:
        return self._j

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        row = np.asarray(self.fn(t), dtype=np.float64)
        return np.tile(row, (self._n, 1))

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        seq = np.array([self.fn(float(t)) for t in times], dtype=np.float64)
        return np.repeat(seq[None], self._n, axis=0)

    def take(self, rows: np.ndarray) -> Schedule:
        return Schedule(self.fn, self._j, len(np.asarray(rows)))
