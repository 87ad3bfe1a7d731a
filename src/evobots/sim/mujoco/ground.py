"""The terrain as geoms of a MuJoCo world body: the floor plane, boxes, a height field.

The floor and boxes carry no friction of their own (robot geoms have ``priority`` 1, so
theirs is the contact's); terrain geoms are collision type 1, affinity 2, so they never
collide with each other (see :mod:`evobots.sim.mujoco.build` for the robot's bits).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..terrain import Heightfield, Terrain
from .looks import hfield_material

TERRAIN_TYPE, TERRAIN_AFFINITY = 1, 2
HFIELD = "terrain_hfield"
#: Depth (m) of a height field's base below its lowest sample when that lies on the floor.
HFIELD_BASE = 0.05


def yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def add_terrain(spec: mujoco.MjSpec, terrain: Terrain, visuals: bool = True) -> list[str]:
    """The terrain's geoms on the world body; their names, for a paired geom's contacts."""
    wb = spec.worldbody
    half = terrain.floor_size / 2
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half, half, 0.05],
                material="floor" if visuals else "", contype=TERRAIN_TYPE,
                conaffinity=TERRAIN_AFFINITY, friction=[0.0, 0.0, 0.0])
    names = ["floor"]
    for i, b in enumerate(terrain.boxes):
        name = f"terrain_{b.name or i}"
        wb.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(b.pos), size=list(b.size),
                    quat=yaw_quat(b.yaw), rgba=list(b.rgba), contype=TERRAIN_TYPE,
                    conaffinity=TERRAIN_AFFINITY, friction=[0.0, 0.0, 0.0])
        names.append(name)
    if terrain.heightfield is not None:
        _heightfield(spec, terrain.heightfield, visuals)
        names.append(HFIELD)
    return names


def _heightfield(spec: mujoco.MjSpec, hf: Heightfield, visuals: bool = True) -> None:
    """The height field as an ``hfield`` asset filled in memory (no file) and its geom.

    MuJoCo rescales elevation data to [0, 1] by its own minimum and maximum (then times
    ``size[2]``, above the geom's z), so the data is given already normalised over
    [lowest, highest] sample and the geom sits at the lowest sample's height: the surface is
    then the plan's heights in metres. The base reaches down to the floor (or a little below
    it when the field touches the floor somewhere), so nothing slips under the field's edge.
    """
    g = hf.grid()
    lo, hi = float(g.min()), float(g.max())
    span = hi - lo
    data = (g - lo) / span if span > 0 else np.zeros_like(g)
    spec.add_hfield(name=HFIELD, size=[hf.half[0], hf.half[1], max(span, 1e-6),
                                       lo if lo > 0 else HFIELD_BASE],
                    nrow=hf.rows, ncol=hf.cols, userdata=data.ravel().tolist())
    if visuals:
        hfield_material(spec, hf)
    spec.worldbody.add_geom(name=HFIELD, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=HFIELD,
                            pos=[hf.pos[0], hf.pos[1], lo], material="hfield" if visuals else "",
                            contype=TERRAIN_TYPE, conaffinity=TERRAIN_AFFINITY,
                            friction=[0.0, 0.0, 0.0])
