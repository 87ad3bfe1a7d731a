"""The start marks drawn into each frame of a tracked replay: a disc where the robot
started and a line from it to the robot, draped over a height field's surface.

A tracking camera keeps the robot still in the picture, so each frame also marks the start
on the floor and the way from it to the robot: the distance walked shows at a glance, and a
gait that goes nowhere looks like one. On a terrain with a height field (seed 001's
mountain) the disc lies on the surface under the start and the line follows the surface,
segment by segment, instead of cutting through the hill.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..sim.terrain import Terrain

#: The start marker: a disc of this radius (m) and colour, and the line's width (pixels).
START_RADIUS = 0.05
START_RGBA = (1.0, 0.85, 0.1, 0.9)
TRAIL_RGBA = (1.0, 1.0, 1.0, 0.9)
TRAIL_WIDTH = 3.0

#: On a height field: the marks float this high (m) above the surface, and the line is cut
#: into segments about this long (m), at most DRAPE_SEGMENTS of them.
DRAPE_LIFT = 0.01
DRAPE_STEP = 0.1
DRAPE_SEGMENTS = 64


def floor_height(model: Any, data: Any) -> float:
    """Height of the ground plane (the first plane geom), 0 without one."""
    import mujoco

    planes = np.flatnonzero(np.asarray(model.geom_type) == mujoco.mjtGeom.mjGEOM_PLANE)
    return float(data.geom_xpos[planes[0], 2]) if len(planes) else 0.0


def _add_disc(scene: Any, centre: np.ndarray, mat: np.ndarray) -> None:
    """Append the start disc at ``centre``, its axis the z axis of ``mat`` (3×3, flat)."""
    import mujoco

    disc = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(disc, mujoco.mjtGeom.mjGEOM_CYLINDER,
                        np.array([START_RADIUS, 0.001, 0.0]), centre, mat,
                        np.array(START_RGBA, dtype=np.float32))
    scene.ngeom += 1


def _add_line(scene: Any, a: np.ndarray, b: np.ndarray) -> None:
    """Append one segment of the start-to-robot line, from ``a`` to ``b``."""
    import mujoco

    line = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(line, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                        np.eye(3).ravel(), np.array(TRAIL_RGBA, dtype=np.float32))
    mujoco.mjv_connector(line, mujoco.mjtGeom.mjGEOM_LINE, TRAIL_WIDTH, a, b)
    scene.ngeom += 1


def mark_start(scene: Any, start: np.ndarray, now: np.ndarray) -> None:
    """Add the start disc and the start-to-robot line (both on the floor) to ``scene``."""
    if scene.ngeom + 2 > scene.maxgeom:
        return  # a full scene keeps its own geoms
    _add_disc(scene, start, np.eye(3).ravel())
    _add_line(scene, start, now)


def _surface_frame(terrain: Terrain, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """The point just above the terrain's surface under (x, y) and a rotation whose z axis is
    the surface normal there (from the height's slope), flattened to a 3×3 matrix."""
    import mujoco

    e = 0.01
    h = terrain.ground_height(np.array([x, x + e, x - e, x, x]),
                              np.array([y, y, y, y + e, y - e]))
    normal = np.array([-(h[1] - h[2]) / (2 * e), -(h[3] - h[4]) / (2 * e), 1.0])
    quat, mat = np.zeros(4), np.zeros(9)
    mujoco.mju_quatZ2Vec(quat, normal / np.linalg.norm(normal))
    mujoco.mju_quat2Mat(mat, quat)
    return np.array([x, y, float(h[0]) + DRAPE_LIFT]), mat


def mark_start_on_surface(scene: Any, terrain: Terrain, start: np.ndarray,
                          now: np.ndarray) -> None:
    """:func:`mark_start` for a terrain with a height field: the disc tilted onto the
    surface under ``start`` and the line draped over the surface up to the point under
    ``now`` (only the x and y of both are used)."""
    room = scene.maxgeom - scene.ngeom - 1
    if room < 1:
        return
    centre, mat = _surface_frame(terrain, float(start[0]), float(start[1]))
    _add_disc(scene, centre, mat)
    dist = float(np.hypot(now[0] - start[0], now[1] - start[1]))
    n = min(room, DRAPE_SEGMENTS, max(1, math.ceil(dist / DRAPE_STEP)))
    s = np.linspace(0.0, 1.0, n + 1)
    xs, ys = start[0] + s * (now[0] - start[0]), start[1] + s * (now[1] - start[1])
    pts = np.stack([xs, ys, terrain.ground_height(xs, ys) + DRAPE_LIFT], axis=1)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        _add_line(scene, a, b)
