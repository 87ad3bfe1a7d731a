"""Stepping a batch of MuJoCo worlds in C: open loop by ``mujoco.rollout``, closed by ``batch``.

- Open-loop policies (no sensor reads): the whole control sequence is computed up front and
  the batch is stepped by ``mujoco.rollout``, never returning to Python between steps.
- Closed-loop policies: ``mujoco.batch.Batch`` steps every individual ``substeps`` physics
  steps on its thread pool (GIL released), then the policy computes the next targets for the
  whole batch at once from the sensor readings.

Both start from each world's settled state (warm start included) and are bit-identical.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from ...controllers.base import Controller
from ..backend import Trajectory
from .readout import (
    controller_inputs,
    own_columns,
    sensor_groups,
    stacked_ctrl_maps,
    trajectory,
)
from .world import MujocoWorld


def open_loop(ws: list[MujocoWorld], targets: np.ndarray, nctrl: int,
              pool: mj_rollout.Rollout, datas: list[mujoco.MjData]) -> list[Trajectory]:
    """The trajectories of worlds of one signature under ``targets (n, >= nctrl, >= nu)``,
    rolled out by ``pool`` in ``datas`` (one per thread of the rollout)."""
    w0 = ws[0]
    k = w0.physics.substeps
    n = len(ws)
    same = all(w is w0 for w in ws)
    # Each world maps targets onto its own joint ranges (bodies of one size may differ).
    mid, half = (w0.ctrl_mid, w0.ctrl_half) if same else stacked_ctrl_maps(ws)
    targets = own_columns(w0, targets[:, :nctrl])
    ctrl = np.repeat(mid[..., None, :] + targets * half[..., None, :], k, axis=1)
    models = w0.model if same else [w.model for w in ws]
    init = np.stack([w.init_state for w in ws])
    warm = np.stack([w.init_warmstart for w in ws])
    for d in datas:
        # rollout stops a run at the first warning it finds counted in its data, and
        # mj_setState leaves the counters alone: an earlier individual's blow-up in this
        # data would cut every later run short after one step.
        for w in d.warning:
            w.number = 0
    # A body without servos has no control columns, from which rollout cannot tell the
    # number of steps (it would return uninitialised states): say it, and send none.
    state, sensordata = pool.rollout(
        models, datas, init, np.ascontiguousarray(ctrl) if ctrl.shape[-1] else None,
        nstep=nctrl * k, initial_warmstart=warm)
    sl = w0.slices
    sample = np.arange(k - 1, nctrl * k, k)
    trajs = []
    for i in range(n):
        st = state[i]
        # A diverged rollout repeats its last state: time stops increasing.
        diverged = bool(np.any(np.diff(st[:, sl["time"]][:, 0]) <= 0))
        trajs.append(trajectory(
            ws[i],
            np.vstack([ws[i].init_state[None], st[sample]]),
            np.vstack([ws[i].init_sensordata[None], sensordata[i][sample]]),
            targets[i], diverged))
    return trajs


def closed_loop(ws: list[MujocoWorld], policy: Controller, nctrl: int,
                threads: int) -> list[Trajectory]:
    """The trajectories of worlds of one signature under a policy that reads their sensors,
    stepped by a ``mujoco.batch.Batch`` of ``threads`` threads."""
    from mujoco import batch as mj_batch

    w0 = ws[0]
    n = len(ws)
    k = w0.physics.substeps
    b = mj_batch.Batch(w0.model, nsim=n, nthread=threads)
    if not all(w is w0 for w in ws):
        b.set_models([w.model for w in ws])
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE.value)
    sl = w0.slices
    init = np.stack([w.init_state for w in ws])
    time, qpos, qvel = b.bind("time"), b.bind("qpos"), b.bind("qvel")
    time[:] = init[:, sl["time"]].reshape(time.shape)
    qpos[:] = init[:, sl["qpos"]]
    qvel[:] = init[:, sl["qvel"]]
    b.bind("qacc_warmstart")[:] = np.stack([w.init_warmstart for w in ws])
    ctrl = b.bind("ctrl")
    sensordata = b.bind("sensordata")
    warning = b.bind("warning") if "warning" in mj_batch.DATA_FIELDS else None
    nstate = init.shape[1]
    states = np.empty((nctrl + 1, n, nstate))
    sens = np.empty((nctrl + 1, n, w0.model.nsensordata))
    states[0] = init
    sens[0] = np.stack([w.init_sensordata for w in ws])
    targets = np.empty((n, nctrl, w0.nu))
    diverged = np.zeros(n, dtype=bool)
    same = all(w is w0 for w in ws)
    mid, half = (w0.ctrl_mid, w0.ctrl_half) if same else stacked_ctrl_maps(ws)
    groups = sensor_groups(ws)
    for c in range(nctrl):
        inputs = controller_inputs(groups, sens[c])
        u = own_columns(w0, np.asarray(policy(c * w0.physics.control_dt, inputs),
                                       dtype=np.float64))
        targets[:, c] = u
        ctrl[:] = mid + u * half
        try:
            b.step(nstep=k)
        except mj_batch.SimulationError as e:
            diverged[np.asarray(e.ids)] = True
        states[c + 1][:, sl["time"]] = np.asarray(time).reshape(n, 1)
        states[c + 1][:, sl["qpos"]] = qpos
        states[c + 1][:, sl["qvel"]] = qvel
        sens[c + 1] = sensordata
        if warning is not None:
            diverged |= np.asarray(warning)[..., 1].reshape(n, -1).sum(axis=1) > 0
    return [trajectory(ws[i], states[:, i], sens[:, i], targets[i], bool(diverged[i]))
            for i in range(n)]
