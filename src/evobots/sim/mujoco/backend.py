"""The MuJoCo backend itself: compile, export, simulate batches (grouped, streamed), record.

It keeps what outlives one call: the rollout's thread pool, a pool of threads for groups
of worlds stepped side by side, and the per-thread ``MjData`` of recently used models.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import ClassVar

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from ...controllers.base import Controller
from ..backend import Backend, PhysicsOptions, Trajectory, World, available_cores
from ..plan import BodyPlan
from ..replay import Poses
from ..terrain import Terrain
from ..worlds import own_world, per_individual
from .build import build_spec
from .messages import quiet_divergence
from .record import record_one
from .stepping import closed_loop, open_loop
from .world import MujocoWorld, compile_settled, compile_world

#: Individuals per rollout call: bounds the per-step state buffers to a few tens of MB.
CHUNK = 32
#: Models whose per-thread MjData are kept between calls.
DATA_CACHE = 4
#: World signatures whose MjData each pool thread keeps (build_and_simulate).
STREAM_DATAS = 4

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
        ws = per_individual(worlds, n, MujocoWorld, "MuJoCo")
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
                trajs = closed_loop([ws[i] for i in idx], sub, nctrl, self.threads)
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
                w = own_world(build(), MujocoWorld, "MuJoCo")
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
        """One rollout of ``ws``: on the backend's pool in its kept datas, or, ``datas``
        given, on the calling thread in those (a rollout without a pool of its own)."""
        pool = self._pool() if datas is None else mj_rollout.Rollout(nthread=0)
        datas = self._thread_datas(ws[0]) if datas is None else datas
        return open_loop(ws, targets, nctrl, pool, datas)

    # ------------------------------------------------------------------ replay
    def record(self, world: World, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
        with quiet_divergence():
            return record_one(own_world(world, MujocoWorld, "MuJoCo"), policy, seconds, fps)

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
