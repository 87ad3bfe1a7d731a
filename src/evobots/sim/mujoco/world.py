"""A compiled MuJoCo world: the model, where its readings live, and its settled start state.

Compiling happens once per plan and terrain (per worker); every individual then starts from
the same settled state: the robot dropped from just above the ground at the terrain's start
with every position servo holding mid-range and every velocity servo holding still (speed 0)
for ``physics.settle`` seconds, the clock reset to 0. The state includes MuJoCo's
solver warm start, so every path that simulates from it (rollout, batch, replay) is
bit-identical.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from ..backend import PhysicsOptions, World
from ..plan import BodyPlan
from ..sensors import SensorLayout
from ..start import start_angles
from ..terrain import Terrain
from .build import SensorIndex, build_spec, ctrl_maps, sensor_index

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


def state_slices(model: mujoco.MjModel, spec: int = FULL) -> dict[str, slice]:
    """Offsets of time, qpos and qvel in an ``mj_getState`` vector of ``spec``."""
    out: dict[str, slice] = {}
    offset = 0
    names = {mujoco.mjtState.mjSTATE_TIME.value: "time", mujoco.mjtState.mjSTATE_QPOS.value: "qpos",
             mujoco.mjtState.mjSTATE_QVEL.value: "qvel"}
    for bit in range(mujoco.mjtState.mjNSTATE.value):
        flag = 1 << bit
        if spec & flag:
            size = mujoco.mj_stateSize(model, flag)
            if flag in names:
                out[names[flag]] = slice(offset, offset + size)
            offset += size
    return out


@dataclass
class MujocoWorld(World):
    plan: BodyPlan
    terrain: Terrain
    physics: PhysicsOptions
    model: mujoco.MjModel
    index: SensorIndex
    layout: SensorLayout
    ctrl_mid: np.ndarray
    ctrl_half: np.ndarray
    init_state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    init_warmstart: np.ndarray = field(default_factory=lambda: np.zeros(0))
    init_sensordata: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slices: dict[str, slice] = field(default_factory=dict)
    #: qvel indices of the hinge joints (free joint and fixed joints excluded).
    hinge_dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: The settle period itself blew up (wild physics settings): every run from this start
    #: counts as unstable.
    unstable_start: bool = False

    @property
    def signature(self) -> tuple[Any, ...]:
        """Models with equal signatures can share one rollout or batch (array sizes only:
        the backend still maps each world's targets and reads its sensors its own way)."""
        m = self.model
        # The per-thread MjData of one model serve every model of its group: the counts that
        # size an MjData's arrays must match (joints and sites too, which evolved creatures
        # can have in other numbers at equal qpos and sensor sizes), and so must the sparsity
        # of the mass matrix and its factor (nM, nC, nD, nB): a body whose inertia is a
        # sphere's is "simple" to MuJoCo and factored with fewer non-zeros, so a data sized
        # for one silently corrupts the other's step. nbuffer covers anything else.
        return (m.nq, m.nv, m.nu, m.ngeom, m.nsensordata, m.npair, m.nbody, m.njnt, m.nsite,
                m.nM, m.nC, m.nD, m.nB, m.nbuffer)

    @property
    def nu(self) -> int:
        """Actuators: a controller's first ``nu`` outputs drive them (a batch of bodies with
        fewer joints than its widest reads the first columns of padded targets)."""
        return len(self.ctrl_mid)

    def targets_to_ctrl(self, targets: np.ndarray) -> np.ndarray:
        """Targets in [-1, 1] (any leading shape, ``nu`` last) to controls: joint angles for
        position servos, speeds (rad/s) for velocity servos; the engine clamps."""
        return self.ctrl_mid + np.asarray(targets) * self.ctrl_half

    def make_data(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)

    def load_start(self, data: mujoco.MjData) -> None:
        """Put ``data`` in the settled start state, exactly as ``mujoco.rollout`` does."""
        mujoco.mj_resetData(self.model, data)
        mujoco.mj_setState(self.model, data, self.init_state, FULL)
        data.qacc_warmstart[:] = self.init_warmstart


def compile_world(plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
                  spec: mujoco.MjSpec | None = None) -> MujocoWorld:
    """Compile (``spec``: the already built spec of this plan and terrain, else one without
    visuals, which only pictures use) and settle."""
    return compile_settled(plan, terrain, physics, spec)[0]


def compile_settled(plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
                    spec: mujoco.MjSpec | None = None) -> tuple[MujocoWorld, mujoco.MjData]:
    """:func:`compile_world`, and the MjData it settled in (free for a first rollout:
    making one costs more than half a millisecond, its arena being 14 MB)."""
    spec = spec or build_spec(plan, terrain, physics, visuals=False)
    model = spec.compile()
    mid, half = ctrl_maps(plan)
    hinge_dofs = np.array([model.jnt_dofadr[model.joint(j.name).id] for j in plan.hinges],
                          dtype=np.int64)
    world = MujocoWorld(plan, terrain, physics, model, sensor_index(model, plan),
                        SensorLayout.from_plan(plan), mid, half, slices=state_slices(model),
                        hinge_dofs=hinge_dofs)
    return world, settle(world)


def settle(world: MujocoWorld) -> mujoco.MjData:
    """Drop the robot with its hinges at their start angles, position servos holding
    mid-range and velocity servos speed 0 (both are ``ctrl_mid``), and let it come to rest;
    store the state. Returns the data it settled in."""
    m = world.model
    d = mujoco.MjData(m)
    for name, angle in start_angles(world.plan).items():
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = angle
    d.ctrl[:] = world.ctrl_mid
    mujoco.mj_forward(m, d)
    n = round(world.physics.settle / m.opt.timestep)
    if n:
        mujoco.mj_step(m, d, nstep=n)
    world.unstable_start = bool(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
                                or not np.isfinite(d.qpos).all())
    d.time = 0.0
    world.init_state = np.empty(mujoco.mj_stateSize(m, FULL))
    mujoco.mj_getState(m, d, world.init_state, FULL)
    world.init_warmstart = d.qacc_warmstart.copy()
    world.init_sensordata = d.sensordata.copy()
    return d


def settled_data(world: MujocoWorld) -> mujoco.MjData:
    """A fresh MjData in the settled start state, with kinematics and sensors computed."""
    d = world.make_data()
    world.load_start(d)
    d.ctrl[:] = world.ctrl_mid
    mujoco.mj_forward(world.model, d)
    return d
