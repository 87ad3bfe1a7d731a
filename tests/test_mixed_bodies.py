"""Different bodies in one batch: each is simulated with its own joint ranges and sensors.

Worlds whose models have equal array sizes share one ``mujoco.rollout`` / ``mujoco.batch``
call (PyBullet runs a batch's individuals one after another, each from its own world's saved
state). Evolved bodies can match in size and still differ in joint ranges (the map from the
controller's [-1, 1] targets to angles) and in their sensor layout (which reading sits where,
and how it is scaled): a batch of them must give every individual the trajectory it gets
alone.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from evobots.robots.quadruped import QuadrupedOptions, quadruped_plan
from evobots.sim.backend import PhysicsOptions, Trajectory
from evobots.sim.mujoco import MujocoBackend, MujocoWorld
from evobots.sim.plan import BodyPlan
from evobots.sim.terrain import Terrain

SECONDS = 0.6
FIELDS = ("time", "root_pos", "up_z", "foot_contact", "body_contact", "cheat", "targets",
          "joint_speed", "root_speed", "sensors")


class Gait:
    """A batch of sine gaits, optionally fed back from the sensors (a closed loop)."""

    def __init__(self, phase: np.ndarray, gain: np.ndarray | None = None) -> None:
        self.phase = phase  # (n, J)
        self.gain = gain  # (n, J, S) or None for an open loop

    @property
    def n(self) -> int:
        return len(self.phase)

    @property
    def reads_sensors(self) -> bool:
        return self.gain is not None

    def reset(self) -> None:
        pass

    def _sine(self, t: np.ndarray) -> np.ndarray:
        return 0.8 * np.sin(2 * np.pi * (1.5 * t[..., None] + self.phase[:, None, :]))

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        u = self._sine(np.array([t]))[:, 0]
        if self.gain is not None:
            u = u + np.einsum("njs,ns->nj", self.gain, sensors - 0.5)
        return np.clip(u, -1.0, 1.0)

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        return None if self.gain is not None else self._sine(times)

    def take(self, rows: np.ndarray) -> Gait:
        return Gait(self.phase[rows], None if self.gain is None else self.gain[rows])


def reordered_sensors(plan: BodyPlan) -> BodyPlan:
    """The same robot whose controller sees its sensors in another order (rays first):
    a sensor layout of the same size with other kinds at each index."""
    control = plan.control_sensors()
    others = [s for s in plan.sensors if s.role != "control"]
    return dataclasses.replace(plan, sensors=tuple(control[::-1] + others))


def bodies() -> list[BodyPlan]:
    return [
        quadruped_plan(),
        # Other joint ranges: the same targets mean other angles, the angle sensors scale
        # differently.
        quadruped_plan(QuadrupedOptions(hip_limit_deg=30.0, knee_lower_deg=10.0,
                                        knee_upper_deg=70.0, spine_limit_deg=15.0)),
        # Other rays (range 2 m) and the sensors in another order.
        reordered_sensors(quadruped_plan(QuadrupedOptions(ray_range=2.0,
                                                          ray_angle_deg=50.0))),
    ]


@pytest.fixture(scope="module")
def worlds() -> list[MujocoWorld]:
    physics = PhysicsOptions(settle=0.2)
    plans = bodies()
    backend = MujocoBackend(threads=2)
    ws = [backend.compile(p, Terrain("flat"), physics) for p in plans]
    backend.close()
    return ws


def policy(n: int, closed: bool) -> Gait:
    rng = np.random.default_rng(3)
    phase = rng.uniform(0, 1, (n, 9))
    return Gait(phase, rng.normal(0, 0.4, (n, 9, 14)) if closed else None)


def assert_same(a: Trajectory, b: Trajectory, what: str) -> None:
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f"{what}: {f}"
        assert np.allclose(x, y, rtol=0, atol=1e-12), f"{what}: {f} differs"
    assert a.diverged == b.diverged


def test_the_bodies_differ_but_share_one_batch(worlds):
    a, b, c = worlds
    assert a.signature == b.signature == c.signature
    assert not np.array_equal(a.ctrl_half, b.ctrl_half)
    assert a.layout.kinds != c.layout.kinds and a.layout.size == c.layout.size


@pytest.mark.parametrize("closed", [False, True], ids=["open-loop", "closed-loop"])
def test_a_mixed_batch_simulates_each_body_as_it_is_alone(worlds, closed):
    # Two individuals per body, interleaved, so no body is the batch's first one only.
    order = [0, 1, 2, 1, 0, 2]
    batch = [worlds[i] for i in order]
    pol = policy(len(order), closed)
    backend = MujocoBackend(threads=2)
    try:
        mixed = backend.simulate(batch, pol, SECONDS)
        alone = [backend.simulate(w, pol.take(np.array([i])), SECONDS)[0]
                 for i, w in enumerate(batch)]
    finally:
        backend.close()
    for i, (m, s) in enumerate(zip(mixed, alone, strict=True)):
        assert_same(m, s, f"individual {i} (body {order[i]})")
    # The bodies really move differently under the same kind of gait.
    assert not np.allclose(alone[1].root_pos, alone[0].root_pos)


@pytest.fixture(scope="module")
def pybullet_backend() -> Any:
    # The MuJoCo tests above run on an install without the pybullet extra.
    return pytest.importorskip("evobots.sim.pybullet", reason="needs the pybullet extra")


@pytest.fixture(scope="module")
def pybullet_worlds(pybullet_backend) -> list[Any]:
    backend = pybullet_backend.PybulletBackend()
    return [backend.compile(p, Terrain("flat"), PhysicsOptions(settle=0.2)) for p in bodies()]


@pytest.mark.parametrize("closed", [False, True], ids=["open-loop", "closed-loop"])
def test_a_mixed_pybullet_batch_simulates_each_body_as_it_is_alone(pybullet_backend,
                                                                    pybullet_worlds, closed):
    order = [0, 1, 2, 1, 0, 2]
    batch = [pybullet_worlds[i] for i in order]
    pol = policy(len(order), closed)
    backend = pybullet_backend.PybulletBackend()
    mixed = backend.simulate(batch, pol, SECONDS)
    alone = [backend.simulate(w, pol.take(np.array([i])), SECONDS)[0]
             for i, w in enumerate(batch)]
    for i, (m, s) in enumerate(zip(mixed, alone, strict=True)):
        assert_same(m, s, f"individual {i} (body {order[i]})")
    assert not np.allclose(alone[1].root_pos, alone[0].root_pos)
