"""The reality gap as data: perturbed physics and imperfect servos and sensors.

Seed 001 (6.2) names "real-world testing, where the disparities between simulation and the
robot appear"; Jakobi (1997) crossed the gap by evaluating controllers under noise. A
:class:`Gap` says how far each quantity may stray; :func:`draw` draws one robot's
:class:`Perturbation` of it from that individual's random numbers:

- the plan (engine-neutral data, as damage is, :mod:`evobots.sim.damage`): each link's mass
  and each servo's torque scaled by their own factor in ``1 ± mass`` and ``1 ± strength``,
  every contact's friction by one factor in ``1 ± friction``;
- the controller (:class:`ImperfectServos`): Gaussian noise on every sensor reading,
  ``latency`` control steps between a target and the servo, and the servo's dead band (the
  thesis's AX-12 servos ignore a target closer than their compliance margin to the one they
  hold), a fraction of each joint's range.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from ..controllers.base import Controller, Wrapped
from .plan import BodyPlan


@dataclass(frozen=True)
class Gap:
    """How far each quantity may stray: factors drawn uniformly in ``1 ± mass`` (per link),
    ``1 ± friction`` (the ground), ``1 ± strength`` (per servo); ``sensor_noise`` the standard
    deviation of each reading's noise (in the controller's sensor units), ``latency`` whole
    control steps, ``dead_band`` a fraction of the joint's range (the [-1, 1] target)."""

    mass: float = 0.0
    friction: float = 0.0
    strength: float = 0.0
    sensor_noise: float = 0.0
    latency: int = 0
    dead_band: float = 0.0

    def describe(self) -> str:
        """The perturbations, in a line (for exported code and plots)."""
        return (f"mass ±{self.mass:g}, friction ±{self.friction:g}, strength "
                f"±{self.strength:g}, sensor noise {self.sensor_noise:g}, latency "
                f"{self.latency} control step(s), dead band {self.dead_band:g}")

    @property
    def touches_plan(self) -> bool:
        return bool(self.mass or self.friction or self.strength)

    @property
    def touches_controller(self) -> bool:
        return bool(self.sensor_noise or self.latency or self.dead_band)


@dataclass(frozen=True)
class Perturbation:
    """One robot's draw: a factor per link mass and per servo torque, one for friction."""

    mass: tuple[float, ...]
    friction: float
    strength: tuple[float, ...]

    def as_json(self) -> dict[str, object]:
        return {"mass": [round(m, 5) for m in self.mass], "friction": round(self.friction, 5),
                "strength": [round(s, 5) for s in self.strength]}


def draw(gap: Gap, plan: BodyPlan, rng: np.random.Generator) -> Perturbation:
    """One robot's perturbation of ``plan`` within ``gap``."""
    def factors(spread: float, n: int) -> tuple[float, ...]:
        return tuple(float(x) for x in 1.0 + spread * rng.uniform(-1.0, 1.0, n))

    mass = factors(gap.mass, len(plan.links))
    friction = factors(gap.friction, 1)[0]
    strength = factors(gap.strength, len(plan.actuators))
    return Perturbation(mass, friction, strength)


def apply(plan: BodyPlan, p: Perturbation) -> BodyPlan:
    """``plan`` with its masses, frictions and servo torques scaled by ``p``."""
    grippy = plan.with_friction(p.friction)
    links = tuple(replace(lk, mass=lk.mass * m)
                  for lk, m in zip(grippy.links, p.mass, strict=True))
    servos = tuple(replace(a, torque_limit=a.torque_limit * s)
                   for a, s in zip(plan.actuators, p.strength, strict=True))
    return replace(grippy, links=links, actuators=servos)


class ImperfectServos(Wrapped):
    """A controller batch seen through noisy sensors and driving servos with a latency and
    a dead band: row i's noise comes from ``rngs[i]``, so every individual's is its own.
    An open-loop batch stays open-loop (noise on sensors it never reads changes nothing)."""

    def __init__(self, inner: Controller, gap: Gap, rngs: list[np.random.Generator]) -> None:
        super().__init__(inner)
        self.gap, self.rngs = gap, rngs
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        zero = np.zeros((self.n, self.n_outputs))
        self._queue: deque[np.ndarray] = deque([zero] * self.gap.latency)
        self._held: np.ndarray | None = None

    def _servo(self, wanted: np.ndarray) -> np.ndarray:
        """The targets the servos act on this step: ``latency`` steps old, and unchanged
        where they moved less than the dead band from the held ones."""
        self._queue.append(wanted)
        late = self._queue.popleft()
        if self._held is None or not self.gap.dead_band:
            self._held = late
        else:
            moved = np.abs(late - self._held) > self.gap.dead_band * 2.0  # range is 2 wide
            self._held = np.where(moved, late, self._held)
        return self._held

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        s = np.asarray(sensors, dtype=np.float64)
        if self.gap.sensor_noise and s.size:
            noise = np.stack([r.normal(0.0, self.gap.sensor_noise, s.shape[1])
                              for r in self.rngs])
            s = s + noise
        return self._servo(np.asarray(self.inner(t, s), dtype=np.float64))

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        seq = self.inner.open_loop(times)
        if seq is None:
            return None
        self.reset()
        return np.stack([self._servo(seq[:, i]) for i in range(seq.shape[1])], axis=1)

    def take(self, rows: np.ndarray) -> ImperfectServos:
        rows = np.asarray(rows)
        return ImperfectServos(self.inner.take(rows), self.gap, [self.rngs[i] for i in rows])
