"""Seed 001's creature motors as an open-loop controller batch: a pulse or sine wave per joint.

The creature framework (seed 001, 001_e0ca6cfaada6d886.txt, 4.2: "the motion of which is
determined by motors") gives every joint a motor from its gene: a square pulse when the
control-waveform gene is at most 0.5, else a sine, with a phase that starts at 0 and
advances by control-freq radians (modulo 2π) *before* each output. The simulation updates the
motors every 24 of PyBullet's 240 Hz steps, so 10 times a second; between updates the last
target holds. The output of update k (k = 0, 1, ...) is therefore ``wave((k + 1) · freq)``
with ``wave(φ) = +1 if φ < π else -1`` (pulse) or ``sin(φ)``: the phase turns at
``10 · freq`` rad/s, at most 1.6 Hz.

Outputs are the servo targets in [-1, 1], one column per hinge, zero-padded to the creature
of the batch with most hinges: the wave times each motor's ``gain`` (see
:class:`evobots.robots.creature.Motors`). In compat mode the gain is 1 — the framework stores
the control-amp gene but never multiplies by it, so its target speeds are the bare ±1 or
sin in rad/s (the velocity servo's ``speed_limit`` is 1 rad/s); in default mode the gain is
the control-amp gene, a fraction of the joint's range. The first update is taken at t = 0
(the framework applies it after the first 1/240 s step, a difference of one physics step).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from .base import ArrayController

TWO_PI = 2.0 * np.pi
#: Seconds between motor updates: every 24 of PyBullet's 240 Hz steps (the same value as
#: :data:`evobots.robots.creature.UPDATE_DT`; controllers do not import robots).
UPDATE_DT = 24 / 240
#: Control times are sums of float steps: a time a hair below a multiple of the update
#: period still counts as that update.
_EPS = 1e-9


class MotorParams(Protocol):
    """One creature's motors, as :class:`evobots.robots.creature.Motors` holds them."""

    @property
    def n(self) -> int: ...
    @property
    def pulse(self) -> np.ndarray: ...
    @property
    def gain(self) -> np.ndarray: ...
    @property
    def freq(self) -> np.ndarray: ...
    @property
    def update_dt(self) -> float: ...


class WaveMotors(ArrayController):
    """Open-loop pulse/sine motors for ``n`` creatures; every array is ``(n, J)``.

    ``pulse``: square wave (else sine); ``gain``: output multiplier (0 for padding columns);
    ``freq``: phase advance per update in rad; ``update_dt``: seconds between updates.
    """

    reads_sensors = False

    def __init__(self, pulse: np.ndarray, gain: np.ndarray, freq: np.ndarray,
                 update_dt: float = UPDATE_DT) -> None:
        self.gain = np.atleast_2d(np.asarray(gain, dtype=np.float64))
        shape = self.shape = self.gain.shape
        self.pulse = np.broadcast_to(np.asarray(pulse, dtype=bool), shape).copy()
        self.freq = np.broadcast_to(np.asarray(freq, dtype=np.float64), shape).copy()
        if update_dt <= 0:
            raise ValueError("update_dt must be > 0")
        self.update_dt = float(update_dt)

    @classmethod
    def from_motors(cls, motors: Sequence[MotorParams], width: int | None = None,
                    update_dt: float | None = None) -> WaveMotors:
        """A batch from per-creature motors (:class:`evobots.robots.creature.Motors`),
        padded with zero-gain columns to ``width`` (default: the most motors of any
        creature). ``update_dt`` None: the motors' own update period, which they must
        share."""
        n = len(motors)
        j = max((m.n for m in motors), default=0) if width is None else width
        if any(m.n > j for m in motors):
            raise ValueError(f"width {j} is less than a creature's {max(m.n for m in motors)} "
                             "motors")
        if update_dt is None:
            dts = {m.update_dt for m in motors}
            if len(dts) > 1:
                raise ValueError("creatures of one batch must share update_dt")
            update_dt = dts.pop() if dts else UPDATE_DT
        pulse = np.zeros((n, j), dtype=bool)
        gain = np.zeros((n, j))
        freq = np.zeros((n, j))
        for i, m in enumerate(motors):
            pulse[i, : m.n], gain[i, : m.n], freq[i, : m.n] = m.pulse, m.gain, m.freq
        return cls(pulse, gain, freq, update_dt)

    @classmethod
    def batch(cls, motors: Sequence[MotorParams], update_dt: float | None = None,
              width: int | None = None) -> WaveMotors:
        """:meth:`from_motors` with the update period first: the motors advance their phase
        by ``freq`` once per ``update_dt`` s (as the framework's advance once per update);
        None: the motors' own period, the framework's 0.1 s."""
        return cls.from_motors(motors, width, update_dt)

    def phase(self, times: np.ndarray) -> np.ndarray:
        """``(n, T, J)`` motor phases (rad, in [0, 2π)) in force at ``times`` (s)."""
        t = np.asarray(times, dtype=np.float64)
        updates = np.floor(t / self.update_dt + _EPS) + 1.0
        return np.mod(updates[None, :, None] * self.freq[:, None, :], TWO_PI)

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        phi = self.phase(times)
        square = np.where(phi < np.pi, 1.0, -1.0)
        wave = np.where(self.pulse[:, None, :], square, np.sin(phi))
        return np.clip(self.gain[:, None, :] * wave, -1.0, 1.0)

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        return self.open_loop(np.array([t]))[:, 0, :]

    def take(self, rows: np.ndarray) -> WaveMotors:
        return WaveMotors(self.pulse[rows], self.gain[rows], self.freq[rows], self.update_dt)
