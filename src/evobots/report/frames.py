"""A replay's frames: the drawing model posed frame by frame, the camera that follows the
robot, and the images rendered from them.

A replay is engine-neutral data (every link's world pose per frame, the body plan and the
terrain), so one renderer draws it whichever engine recorded it: :func:`drawing_model`
builds a MuJoCo model from the replay's plan and terrain in which every link is a mocap
body (``build_spec(..., drawing=True)``), and :class:`Drawing` poses it frame by frame.

The camera follows ``replay.track_body``: it looks at the centre of mass of that link and
the links below it in the plan (for the root, the robot's, as MuJoCo's tracking camera did
on the physics model), at a distance fitted to their size; without a tracked body it frames
the whole model. Each frame of a tracked replay also gets the start marks of
:mod:`.overlays`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.plan import BodyPlan
from ..sim.replay import Replay
from .overlays import floor_height, mark_start, mark_start_on_surface


@dataclass(frozen=True)
class View:
    """Tracking-camera angles (degrees) and distance as a multiple of the body's size."""

    azimuth: float = 120.0
    elevation: float = -22.0
    size_factor: float = 4.0
    min_distance: float = 0.6


DEFAULT_VIEW = View()


def drawing_model(replay: Replay) -> Any:
    """A MuJoCo model to draw ``replay`` in: its plan and terrain, every link a mocap body."""
    from ..sim.backend import PhysicsOptions
    from ..sim.mujoco.build import build_spec

    replay.check()
    return build_spec(replay.plan, replay.terrain, PhysicsOptions(), drawing=True).compile()


def _subtree(plan: BodyPlan, root: str) -> list[str]:
    """``root`` and the links below it (parents always precede children)."""
    inside = {root}
    for lk in plan.links:
        if lk.parent in inside:
            inside.add(lk.name)
    return [lk.name for lk in plan.links if lk.name in inside]


class Drawing:
    """A replay posed frame by frame in a drawing model (default: a new
    :func:`drawing_model`; pass a renderer's ``model`` to draw with that renderer)."""

    def __init__(self, replay: Replay, model: Any = None) -> None:
        import mujoco

        replay.check()
        self.replay = replay
        self.model = model if model is not None else drawing_model(replay)
        m = self.model
        names = [lk.name for lk in replay.plan.links]
        bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        mocap = [int(m.body_mocapid[b]) if b >= 0 else -1 for b in bodies]
        if min(mocap, default=-1) < 0:
            raise ValueError(f"the drawing model has no mocap body for every link of body "
                             f"plan {replay.plan.name}: make it with drawing_model(replay)")
        self._mocap = np.array(mocap)
        self.data = mujoco.MjData(m)
        self.tracked: np.ndarray | None = None  # body ids the camera follows
        self._all = False
        if replay.track_body is not None:
            inside = set(_subtree(replay.plan, replay.track_body))
            self.tracked = np.array([b for b, n in zip(bodies, names, strict=True)
                                     if n in inside])
            self._all = len(inside) == len(names)
            self._mass = np.asarray(m.body_mass)[self.tracked]
        self._pos = np.asarray(replay.pos, dtype=np.float64)
        self._quat = np.asarray(replay.quat, dtype=np.float64)

    def pose(self, t: int) -> Any:
        """Put frame ``t`` into ``data`` (kinematics, lights and rays computed); returns it."""
        import mujoco

        d = self.data
        d.mocap_pos[self._mocap] = self._pos[t]
        d.mocap_quat[self._mocap] = self._quat[t]
        d.time = t / self.replay.fps
        mujoco.mj_forward(self.model, d)
        return d

    def com(self) -> np.ndarray:
        """Centre of mass of the tracked links in the posed frame (the world body's subtree
        for the whole robot: every link hangs on it)."""
        if self.tracked is None:
            raise ValueError("the replay tracks no body")
        if self._all:
            return np.array(self.data.subtree_com[0])
        xipos = np.asarray(self.data.xipos)[self.tracked]
        return np.asarray((self._mass[:, None] * xipos).sum(axis=0) / self._mass.sum())


def make_camera(drawing: Drawing, view: View = DEFAULT_VIEW) -> Any:
    """The camera for ``drawing``, sized on the pose it holds (after :meth:`Drawing.pose`);
    a tracking camera's ``lookat`` is to follow :meth:`Drawing.com` frame by frame."""
    import mujoco

    model, data = drawing.model, drawing.data
    cam = mujoco.MjvCamera()
    if drawing.tracked is None:
        mujoco.mjv_defaultFreeCamera(model, cam)
        return cam
    mask = np.isin(np.asarray(model.geom_bodyid), drawing.tracked)
    mask &= np.asarray(model.geom_type) != mujoco.mjtGeom.mjGEOM_PLANE
    com = drawing.com()
    if mask.any():
        reach = np.linalg.norm(data.geom_xpos[mask] - com, axis=1) + model.geom_rbound[mask]
        size = float(reach.max())
    else:
        size = 0.0
    # A free camera whose lookat follows the tracked centre of mass draws exactly what
    # MuJoCo's tracking camera drew on the physics model.
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = max(view.size_factor * size, view.min_distance)
    cam.azimuth = view.azimuth
    cam.elevation = view.elevation
    cam.lookat[:] = com
    return cam


def iter_frames(replay: Replay, renderer: Any, frames: Any = None,
                view: View = DEFAULT_VIEW) -> Iterator[np.ndarray]:
    """Render the given frame indices (default all) as (height, width, 3) uint8 images;
    ``renderer`` is one opened on this replay (``open_renderer(replay, ...)``)."""
    drawing = Drawing(replay, renderer.model)
    data = drawing.pose(0)
    cam = make_camera(drawing, view)
    tracked = drawing.tracked is not None
    # A height field's surface is not the floor's height: the marks follow it.
    drape = replay.terrain.heightfield is not None
    if tracked:
        floor = floor_height(drawing.model, data) + 0.002  # just above it, never inside it
        start = np.array([*drawing.com()[:2], floor])
    order = range(replay.frames) if frames is None else frames
    for t in order:
        drawing.pose(t)
        if tracked:
            com = drawing.com()
            cam.lookat[:] = com
        renderer.update_scene(data, camera=cam)
        if tracked and drape:
            mark_start_on_surface(renderer.scene, replay.terrain, start, com)
        elif tracked:
            mark_start(renderer.scene, start, np.array([*com[:2], floor]))
        yield renderer.render()
