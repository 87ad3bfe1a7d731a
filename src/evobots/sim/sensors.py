"""Sensor readings as the controller sees them: engine values scaled to fixed ranges.

Backends report raw values per sensor of the plan (joint angle in rad, summed touch normal
force in N, ray distance in m or -1 for no hit); :class:`SensorLayout` turns those into the
controller's vector (thesis 3.1.2):

- joint angles scaled to [-1, 1] over each joint's range (the same map as the targets);
- joint speeds as a fraction of the joint's servo speed limit, clipped to [-1, 1];
- tilt: the world-vertical component of a link axis, as it is (-1 to 1);
- touch: 1 when touching, else 0;
- distance rays: distance / range clipped to [0, 1], 1 when nothing is within range
  (the thesis's 0..500 cm scaled to 0.00..1.00).

Only ``role="control"`` sensors are in the vector; the anti-cheat sensors are read separately
by the fitness and never reach the controller. :data:`SENSOR_GROUPS` names the kinds a
controller may pick (``controller.sensors = ["joints"]``): seed 002's 4.9 ("Joint angle
sensors") reads the joint angles, one per leg joint (3.1.2), and its distance sensors "were
never used" in runs (3.1.3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .plan import DEFAULT_SPEED_SCALE, BodyPlan

#: The sensor groups a controller may read, by the kind of sensor each holds.
SENSOR_GROUPS = {"joints": "joint_angle", "speeds": "joint_speed", "touch": "touch",
                 "rays": "range", "tilt": "tilt"}

#: Newtons of summed normal force above which a touch sensor reads 1 (filters solver noise).
TOUCH_THRESHOLD = 1e-3


@dataclass(frozen=True)
class SensorLayout:
    """The controller's sensor vector of a plan, and how to compute it from raw readings."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    #: Per sensor: (offset, scale) for joint angles and speeds (and 0, 1 for tilt), max
    #: range for rays, unused for touch.
    offset: np.ndarray
    scale: np.ndarray
    #: Masks of each kind, made once: process() runs every control step.
    _joint: np.ndarray = field(init=False, repr=False)
    _touch: np.ndarray = field(init=False, repr=False)
    _ray: np.ndarray = field(init=False, repr=False)
    _speed: np.ndarray = field(init=False, repr=False)
    _any_speed: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        kinds = np.asarray(self.kinds)
        # Tilt reads as it is: the joints' map with offset 0 and scale 1.
        object.__setattr__(self, "_joint", np.isin(kinds, ("joint_angle", "joint_speed",
                                                           "tilt")))
        object.__setattr__(self, "_speed", kinds == "joint_speed")
        object.__setattr__(self, "_any_speed", bool((kinds == "joint_speed").any()))
        object.__setattr__(self, "_touch", kinds == "touch")
        object.__setattr__(self, "_ray", kinds == "range")

    @classmethod
    def from_plan(cls, plan: BodyPlan) -> SensorLayout:
        sensors = plan.control_sensors()
        offset = np.zeros(len(sensors))
        scale = np.ones(len(sensors))
        for i, s in enumerate(sensors):
            if s.kind == "joint_angle":
                j = plan.joint(s.target)
                offset[i], scale[i] = j.mid, j.half_range
            elif s.kind == "joint_speed":
                servo = [a for a in plan.actuators if a.joint == s.target]
                scale[i] = servo[0].speed_limit if servo else DEFAULT_SPEED_SCALE
            elif s.kind == "range":
                scale[i] = s.max_range
        return cls(tuple(s.name for s in sensors), tuple(s.kind for s in sensors), offset, scale)

    @property
    def size(self) -> int:
        return len(self.names)

    def process(self, raw: np.ndarray) -> np.ndarray:
        """Raw readings (..., S) of the control sensors, in plan order, to controller units."""
        raw = np.asarray(raw, dtype=np.float64)
        out = np.empty_like(raw)
        j, t, r = self._joint, self._touch, self._ray
        out[..., j] = (raw[..., j] - self.offset[j]) / self.scale[j]
        if self._any_speed:
            out[..., self._speed] = np.clip(out[..., self._speed], -1.0, 1.0)
        out[..., t] = raw[..., t] > TOUCH_THRESHOLD
        dist = raw[..., r]
        out[..., r] = np.where(dist < 0, 1.0, np.clip(dist / self.scale[r], 0.0, 1.0))
        return out

    def index(self, name: str) -> int:
        return self.names.index(name)

    def columns(self, groups: list[str]) -> np.ndarray:
        """The positions in the vector of the sensors of ``groups`` (names of
        :data:`SENSOR_GROUPS`), group by group in the order given, plan order within one."""
        return np.array([i for g in groups for i, kind in enumerate(self.kinds)
                         if kind == SENSOR_GROUPS[g]], dtype=np.int64)

