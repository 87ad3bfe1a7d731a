"""The MuJoCo backend: compile with ``mujoco.MjSpec``, simulate batches in C.

- Open-loop policies (no sensor reads): the whole control sequence is computed up front and
  the batch is stepped by ``mujoco.rollout`` on a persistent thread pool, never returning to
  Python between steps. Worlds of different array sizes cannot share a rollout (evolved
  creatures mostly differ): with more than one thread such groups are stepped side by side,
  one rollout per group on a thread of its own, instead of one after another.
- Closed-loop policies: ``mujoco.batch.Batch`` steps every individual ``substeps`` physics
  steps on its thread pool (GIL released), then the policy computes the next targets for the
  whole batch at once from the sensor readings.
- Replays: one ``MjData``, ``mj_step`` per physics step, recording every link's world pose
  at the frame rate (engine-neutral :class:`~evobots.sim.replay.Poses`).

All three start from the same settled state (warm start included) and are bit-identical.

Worlds whose models have the same array sizes share one rollout or batch even when their
bodies differ (evolved joint ranges, another sensor layout): each world keeps its own map
from targets to angles and its own sensor processing, so an individual's trajectory is the
one it gets simulated alone (``tests/test_mixed_bodies.py``, ``tests/test_mujoco_bodies.py``).

A batch of bodies with different numbers of servos (evolved creatures) gets one controller
batch as wide as the widest body: each world takes the first ``nu`` columns of the targets
(the rest is padding) and its trajectory's ``targets`` holds those columns only.

Importing this module routes MuJoCo's warnings to ``sys.stderr`` (unless the program has
installed a handler of its own): MuJoCo's default handler also appends every warning to a
``MUJOCO_LOG.TXT`` in the current directory, which would litter wherever a run is started.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import ClassVar

from ... import _gl

_gl.configure()  # before mujoco reads MUJOCO_GL, once, at its import

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from ...controllers.base import Controller
from ..backend import Backend, PhysicsOptions, Trajectory, World, available_cores
from ..plan import BodyPlan
from ..replay import Poses
from ..sensors import TOUCH_THRESHOLD, SensorLayout
from ..terrain import Terrain
from .build import build_spec
from .world import MujocoWorld, compile_settled, compile_world, settle

#: Individuals per rollout call: bounds the per-step state buffers to a few tens of MB.
CHUNK = 32
#: Models whose per-thread MjData are kept between calls.
DATA_CACHE = 4
#: World signatures whose MjData each pool thread keeps (build_and_simulate).
STREAM_DATAS = 4


def _print_warning(message: str) -> None:
    print(f"MuJoCo warning: {message}", file=sys.stderr)


def route_warnings() -> None:
    """Send MuJoCo's warnings to stderr instead of stdout plus ``MUJOCO_LOG.TXT``; a
    handler the program installed itself is kept."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_print_warning)


route_warnings()


class MujocoBackend(Backend):
    name = "mujoco"
    formats: ClassVar[tuple[str, ...]] = ("mjcf",)

    def __init__(self, threads: int | None = None) -> None:
        self.threads = max(1, threads or available_cores())
        self._rollout: mj_rollout.Rollout | None = None
        self._groups: ThreadPoolExecutor | None = None
        # Per-thread MjData of recently used models. The model is kept alongside so that its
        # id cannot be reused by a new model while the entry lives; a few entries suffice
        # (one world per terrain; per-individual layouts would otherwise grow it forever).
        self._datas: dict[int, tuple[mujoco.MjModel, list[mujoco.MjData]]] = {}
        # Per pool thread: MjData of the models it rolled out last (build_and_simulate).
        self._local = threading.local()
        # The model compiled last and the data it was settled in (see compile).
        self._spare: tuple[mujoco.MjModel, mujoco.MjData] | None = None

    # ------------------------------------------------------------------ compile / export
    def compile(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions) -> MujocoWorld:
        with quiet_divergence():  # a settle that explodes makes every individual unstable
            world, data = compile_settled(plan, terrain, physics)
        # The last compile's data, for build_and_simulate to roll that world out in.
        self._spare = (world.model, data)
        return world

    def export(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
               fmt: str) -> str:
        if fmt != "mjcf":
            raise ValueError(f"format {fmt!r}: the MuJoCo backend writes {', '.join(self.formats)}")
        spec = build_spec(plan, terrain, physics)
        world = compile_world(plan, terrain, physics, spec)
        m = world.model
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, world.init_state, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
        # The settled start as a keyframe, so a viewer can load the exact evaluation start.
        spec.add_key(name="settled", qpos=d.qpos.tolist(), qvel=d.qvel.tolist(),
                     ctrl=world.ctrl_mid.tolist())
        return str(spec.to_xml())

    # ------------------------------------------------------------------ simulate
    def simulate(self, worlds: World | list[World], policy: Controller,
                 seconds: float) -> list[Trajectory]:
        with quiet_divergence():
            return self._simulate(worlds, policy, seconds)

    def _simulate(self, worlds: World | list[World], policy: Controller,
                  seconds: float) -> list[Trajectory]:
        n = policy.n
        ws = [_mujoco(w) for w in (worlds if isinstance(worlds, list) else [worlds] * n)]
        if len(ws) != n:
            raise ValueError(f"{len(ws)} worlds for {n} individuals")
        w0 = ws[0]
        phys = w0.physics
        nctrl = phys.control_steps(seconds)
        times = np.arange(nctrl) * phys.control_dt
        policy.reset()
        targets = None if policy.reads_sensors else policy.open_loop(times)
        out: list[Trajectory | None] = [None] * n
        # Individuals whose models differ in size (a random layout that placed fewer boxes)
        # are simulated in separate groups.
        groups: dict[tuple[object, ...], list[int]] = {}
        for i, w in enumerate(ws):
            groups.setdefault(w.signature, []).append(i)
        if targets is not None and self.threads > 1 and len(groups) > 1:
            # Each group on one thread of its own, the groups side by side (rollout releases
            # the GIL); the datas are fetched here, so no two threads share one.
            jobs = [(idx, [ws[i] for i in idx]) for idx in groups.values()]
            datas = [self._thread_datas(group[0], 1) for _, group in jobs]
            runs = self._group_pool().map(
                lambda job, d: self._open_loop_chunks(job[1], targets[job[0]], nctrl, d),
                jobs, datas)
            for (idx, _), trajs in zip(jobs, runs, strict=True):
                for i, t in zip(idx, trajs, strict=True):
                    out[i] = t
            return [t for t in out if t is not None]
        for idx in groups.values():
            if targets is not None:
                trajs = self._open_loop_chunks([ws[i] for i in idx], targets[idx], nctrl)
                for i, t in zip(idx, trajs, strict=True):
                    out[i] = t
            else:
                sub = policy if len(idx) == n else policy.take(np.asarray(idx))
                trajs = self._closed_loop([ws[i] for i in idx], sub, nctrl)
                for i, t in zip(idx, trajs, strict=True):
                    out[i] = t
        return [t for t in out if t is not None]

    def build_and_simulate(self, builders: Sequence[Callable[[], World]], policy: Controller,
                           seconds: float) -> list[tuple[World, Trajectory] | ValueError]:
        """With more than one thread and an open-loop policy, each world is rolled out on
        the thread pool as soon as it is built, so compiling the later worlds (Python, on
        this thread) overlaps simulating the earlier ones (C, GIL released): the cold
        evaluation of a population of different bodies. Each rollout starts from its
        world's settled state on a data of its pool thread's own, so the trajectories are
        the one-thread backend's, bit for bit."""
        if self.threads == 1 or policy.reads_sensors or len(builders) < 2:
            return super().build_and_simulate(builders, policy, seconds)
        with quiet_divergence():
            return self._build_and_stream(builders, policy, seconds)

    def _build_and_stream(self, builders: Sequence[Callable[[], World]], policy: Controller,
                          seconds: float) -> list[tuple[World, Trajectory] | ValueError]:
        policy.reset()
        pool = self._group_pool()
        out: list[tuple[World, Trajectory] | ValueError | None] = [None] * len(builders)
        running: list[tuple[int, MujocoWorld, Future[list[Trajectory]]]] = []
        targets: np.ndarray | None = None
        nctrl = 0
        for i, build in enumerate(builders):
            try:
                w = _mujoco(build())
            except ValueError as e:
                out[i] = e
                continue
            if targets is None:  # the physics is the first world's, as in simulate
                nctrl = w.physics.control_steps(seconds)
                targets = policy.open_loop(np.arange(nctrl) * w.physics.control_dt)
                if targets is None:
                    raise ValueError("an open-loop policy gave no targets")
            spare = None
            if self._spare is not None and self._spare[0] is w.model:  # compiled just now
                spare, self._spare = self._spare[1], None
            running.append((i, w, pool.submit(self._stream_one, w, targets[i : i + 1],
                                              nctrl, spare)))
        for i, w, future in running:
            out[i] = (w, future.result()[0])
        return out  # type: ignore[return-value]

    def _stream_one(self, world: MujocoWorld, targets: np.ndarray, nctrl: int,
                    spare: mujoco.MjData | None = None) -> list[Trajectory]:
        """One world's rollout on the calling pool thread, with that thread's own data:
        one per world signature, which serves every model of that signature as it serves a
        group's rollout (a new data costs more than half a millisecond: its arena is 14 MB);
        ``spare``, the data the world was just settled in, is taken for it first."""
        cache: OrderedDict[tuple[object, ...], mujoco.MjData] | None = getattr(
            self._local, "datas", None)
        if cache is None:
            cache = self._local.datas = OrderedDict()
        key = world.signature
        data = spare if spare is not None else cache.get(key)
        if data is None:
            data = mujoco.MjData(world.model)
        cache[key] = data
        cache.move_to_end(key)
        while len(cache) > STREAM_DATAS:
            cache.popitem(last=False)
        return self._open_loop([world], targets, nctrl, [data])

    def _pool(self) -> mj_rollout.Rollout:
        if self._rollout is None:
            self._rollout = mj_rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)
        return self._rollout

    def _group_pool(self) -> ThreadPoolExecutor:
        if self._groups is None:
            self._groups = ThreadPoolExecutor(max_workers=self.threads,
                                              thread_name_prefix="evobots-mujoco")
        return self._groups

    def _open_loop_chunks(self, ws: list[MujocoWorld], targets: np.ndarray, nctrl: int,
                          datas: list[mujoco.MjData] | None = None) -> list[Trajectory]:
        """One group's trajectories, :data:`CHUNK` individuals per rollout; ``datas`` given:
        on the calling thread with those datas (one per thread of the rollout)."""
        out: list[Trajectory] = []
        for s in range(0, len(ws), CHUNK):
            out += self._open_loop(ws[s : s + CHUNK], targets[s : s + CHUNK], nctrl, datas)
        return out

    def _thread_datas(self, world: MujocoWorld, count: int | None = None) -> list[mujoco.MjData]:
        """``count`` (default: one per thread) MjData of the world's model, kept for the next
        call."""
        key = id(world.model)
        entry = self._datas.get(key)
        if entry is None:
            if len(self._datas) >= DATA_CACHE:
                del self._datas[next(iter(self._datas))]
            entry = self._datas[key] = (world.model, [])
        datas = entry[1]
        count = count or self.threads
        while len(datas) < count:
            datas.append(mujoco.MjData(world.model))
        return datas[:count]

    def _open_loop(self, ws: list[MujocoWorld], targets: np.ndarray, nctrl: int,
                   datas: list[mujoco.MjData] | None = None) -> list[Trajectory]:
        w0 = ws[0]
        k = w0.physics.substeps
        n = len(ws)
        same = all(w is w0 for w in ws)
        # Each world maps targets onto its own joint ranges (bodies of one size may differ).
        mid, half = (w0.ctrl_mid, w0.ctrl_half) if same else _ctrl_maps(ws)
        targets = _own_columns(w0, targets[:, :nctrl])
        ctrl = np.repeat(mid[..., None, :] + targets * half[..., None, :], k, axis=1)
        models = w0.model if same else [w.model for w in ws]
        init = np.stack([w.init_state for w in ws])
        warm = np.stack([w.init_warmstart for w in ws])
        # Given datas: stepped on this thread (a rollout without a pool of its own).
        pool = self._pool() if datas is None else mj_rollout.Rollout(nthread=0)
        datas = self._thread_datas(w0) if datas is None else datas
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
            trajs.append(_trajectory(
                ws[i],
                np.vstack([ws[i].init_state[None], st[sample]]),
                np.vstack([ws[i].init_sensordata[None], sensordata[i][sample]]),
                targets[i], diverged))
        return trajs

    def _closed_loop(self, ws: list[MujocoWorld], policy: Controller,
                     nctrl: int) -> list[Trajectory]:
        from mujoco import batch as mj_batch

        w0 = ws[0]
        n = len(ws)
        k = w0.physics.substeps
        b = mj_batch.Batch(w0.model, nsim=n, nthread=self.threads)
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
        mid, half = (w0.ctrl_mid, w0.ctrl_half) if same else _ctrl_maps(ws)
        groups = _sensor_groups(ws)
        for c in range(nctrl):
            inputs = _controller_inputs(groups, sens[c])
            u = _own_columns(w0, np.asarray(policy(c * w0.physics.control_dt, inputs),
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
        return [_trajectory(ws[i], states[:, i], sens[:, i], targets[i], bool(diverged[i]))
                for i in range(n)]

    # ------------------------------------------------------------------ replay
    def record(self, world: World, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
        with quiet_divergence():
            return self._record(_mujoco(world), policy, seconds, fps)

    def _record(self, world: MujocoWorld, policy: Controller, seconds: float,
                fps: int) -> tuple[Poses, Trajectory]:
        if policy.n != 1:
            raise ValueError("record replays one individual")
        m = world.model
        phys = world.physics
        k = phys.substeps
        nctrl = phys.control_steps(seconds)
        times = np.arange(nctrl) * phys.control_dt
        policy.reset()
        seq = None if policy.reads_sensors else policy.open_loop(times)
        d = mujoco.MjData(m)
        world.load_start(d)
        nstate = len(world.init_state)
        states = np.empty((nctrl + 1, nstate))
        sens = np.empty((nctrl + 1, m.nsensordata))
        states[0], sens[0] = world.init_state, world.init_sensordata
        targets = np.empty((nctrl, world.nu))
        dt = m.opt.timestep
        # Frames at 0, 1/fps, ... up to but excluding ``seconds``: ``seconds · fps`` frames
        # make a video exactly ``seconds`` long.
        nframes = max(1, round(seconds * fps))
        # Link poses come from a second MjData's kinematics (after mj_step, d.xpos lags
        # d.qpos by a step), so the simulated data is never touched.
        links = np.array([m.body(lk.name).id for lk in world.plan.links])
        kin = mujoco.MjData(m)
        pos = np.empty((nframes, len(links), 3))
        quat = np.empty((nframes, len(links), 4))

        def frame(f: int) -> None:
            kin.qpos[:] = d.qpos
            mujoco.mj_kinematics(m, kin)
            pos[f], quat[f] = kin.xpos[links], kin.xquat[links]

        frame(0)
        next_frame = 1
        diverged = False
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        for c in range(nctrl):
            if seq is not None:
                u = _own_columns(world, seq[0, c])
            else:
                inputs = world.layout.process(sens[c][world.index.control])[None]
                u = _own_columns(world, np.asarray(policy(c * phys.control_dt, inputs))[0])
            targets[c] = u
            d.ctrl[:] = world.targets_to_ctrl(u)
            step, end = c * k, (c + 1) * k
            while step < end:
                # Step in C up to the next frame due (or the next control update); equal to
                # stepping one by one, so replays stay identical to evaluations.
                due = (math.ceil((next_frame / fps - 1e-12) / dt) if next_frame < nframes
                       else end)
                n = min(end, max(step + 1, due)) - step
                mujoco.mj_step(m, d, nstep=n)
                step += n
                while next_frame < nframes and next_frame / fps <= step * dt + 1e-12:
                    frame(next_frame)
                    next_frame += 1
            mujoco.mj_getState(m, d, states[c + 1], full)
            sens[c + 1] = d.sensordata
            if not diverged and any(w.number for w in d.warning):
                diverged = True
        if next_frame < nframes:  # seconds shorter than a control step: hold the pose
            pos[next_frame:], quat[next_frame:] = pos[next_frame - 1], quat[next_frame - 1]
        return Poses(pos, quat), _trajectory(world, states, sens, targets, diverged)

    def close(self) -> None:
        if self._rollout is not None:
            self._rollout.close()
            self._rollout = None
        if self._groups is not None:
            self._groups.shutdown()
            self._groups = None
        self._datas.clear()
        self._local = threading.local()
        self._spare = None


#: Warnings about one individual's numerics (see :func:`quiet_divergence`).
QUIET_WARNINGS = ("simulation is unstable", "Inertia matrix is too close to singular",
                  "Linesearch objective is not convex")


@contextlib.contextmanager
def quiet_divergence() -> Iterator[None]:
    """Silence MuJoCo's warnings about one individual's numerics while simulating: divergence
    is read from the data and labels that individual ``unstable``, and an evolved body's
    near-singular inertia or non-convex line search is its own business, so a run of
    thousands of random bodies does not fill the terminal. Other warnings still print."""
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if any(m in message for m in QUIET_WARNINGS):
            return
        (previous or _print_warning)(message)

    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def _mujoco(world: World) -> MujocoWorld:
    if not isinstance(world, MujocoWorld):
        raise TypeError(f"the MuJoCo backend cannot simulate a {type(world).__name__}")
    return world


def _own_columns(world: MujocoWorld, targets: np.ndarray) -> np.ndarray:
    """The first ``world.nu`` columns of targets ``(..., J)``: the ones that drive this
    world's servos when the batch's controllers are padded to a wider body's."""
    nu = world.nu
    if targets.shape[-1] < nu:
        raise ValueError(f"the controllers give {targets.shape[-1]} targets; body plan "
                         f"{world.plan.name} has {nu} servos")
    return targets if targets.shape[-1] == nu else targets[..., :nu]


def _ctrl_maps(ws: list[MujocoWorld]) -> tuple[np.ndarray, np.ndarray]:
    """Every world's own target-to-angle map, stacked: ``mid (n, nu)``, ``half (n, nu)``."""
    return np.stack([w.ctrl_mid for w in ws]), np.stack([w.ctrl_half for w in ws])


#: Worlds that read their controller's sensors alike: (layout, control addresses, rows).
SensorGroup = tuple[SensorLayout, np.ndarray, np.ndarray | None]


def _sensor_groups(ws: list[MujocoWorld]) -> list[SensorGroup]:
    """The batch's rows grouped by how their sensor vector is made (layout and sensordata
    addresses), so each group is processed in one vectorised call; one group of all rows
    (``rows`` None) when every world reads alike, the usual case."""
    w0 = ws[0]
    if all(w.layout is w0.layout and w.index is w0.index for w in ws):
        return [(w0.layout, w0.index.control, None)]
    keyed: dict[tuple[object, ...], list[int]] = {}
    first: dict[tuple[object, ...], MujocoWorld] = {}
    for i, w in enumerate(ws):
        lay = w.layout
        key = (lay.names, lay.kinds, lay.offset.tobytes(), lay.scale.tobytes(),
               w.index.control.tobytes())
        keyed.setdefault(key, []).append(i)
        first.setdefault(key, w)
    sizes = {w.layout.size for w in first.values()}
    if len(sizes) > 1:
        raise ValueError(f"one batch of worlds gives controllers {sorted(sizes)} sensors: "
                         "a policy needs one sensor vector size")
    if len(keyed) == 1:
        return [(w0.layout, w0.index.control, None)]
    return [(first[key].layout, first[key].index.control, np.asarray(rows))
            for key, rows in keyed.items()]


def _controller_inputs(groups: list[SensorGroup], sensordata: np.ndarray) -> np.ndarray:
    """The controller's sensor vectors ``(n, S)`` from raw ``sensordata (n, nsensordata)``."""
    if len(groups) == 1:
        lay, control, _ = groups[0]
        return lay.process(sensordata[:, control])
    out = np.empty((len(sensordata), groups[0][0].size))
    for lay, control, rows in groups:
        out[rows] = lay.process(sensordata[rows][:, control])
    return out


def _trajectory(world: MujocoWorld, states: np.ndarray, sensordata: np.ndarray,
                targets: np.ndarray, diverged: bool) -> Trajectory:
    sl = world.slices
    qpos = states[:, sl["qpos"]]
    qvel = states[:, sl["qvel"]]
    w, x, y = qpos[:, 3], qpos[:, 4], qpos[:, 5]
    norm2 = w * w + x * x + y * y + qpos[:, 6] ** 2
    up_z = 1.0 - 2.0 * (x * x + y * y) / np.where(norm2 > 0, norm2, 1.0)
    idx = world.index
    finite = bool(np.isfinite(states).all() and np.isfinite(sensordata).all())
    return Trajectory(
        time=states[:, sl["time"]][:, 0].copy(),
        root_pos=qpos[:, :3].copy(),
        up_z=up_z,
        foot_contact=sensordata[:, idx.feet] > 0.5,  # contacts found: 0, 1, ...
        body_contact=np.asarray((sensordata[:, idx.body] > 0.5).any(axis=1)) if len(idx.body)
        else np.zeros(len(states), dtype=bool),
        cheat=np.asarray((sensordata[:, idx.cheat] > TOUCH_THRESHOLD).any(axis=1))
        if len(idx.cheat)
        else np.zeros(len(states), dtype=bool),
        targets=np.asarray(targets, dtype=np.float64),
        joint_speed=np.abs(qvel[:, world.hinge_dofs]).max(axis=1) if len(world.hinge_dofs)
        else np.zeros(len(states)),
        root_speed=np.linalg.norm(qvel[:, :3], axis=1),
        sensors=world.layout.process(sensordata[:, idx.control]),
        diverged=diverged or not finite or world.unstable_start,
    )


__all__ = ["MujocoBackend", "MujocoWorld", "compile_world", "settle"]
