"""What only a picture of a MuJoCo world uses: floor and sky textures, headlight, the sun.

None of it touches the physics: a simulation model is built without it
(``build_spec(..., visuals=False)``) and simulates exactly as with it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..plan import BodyPlan
from ..terrain import Heightfield


def add_visuals(spec: mujoco.MjSpec) -> None:
    """The floor's checker material, the sky box and the headlight's colour."""
    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.32, 0.36, 0.4], rgb2=[0.26, 0.3, 0.34],
                           mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.5, 0.55, 0.6])
    # texrepeat is per metre and a checker tile holds 2 × 2 squares: 10 cm squares, edge lines
    # every 20 cm, so the distance a robot travels can be read off a video.
    mat = spec.add_material(name="floor", texrepeat=[5, 5], texuniform=True, reflectance=0.05)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=64, height=64,
                     rgb1=[0.55, 0.7, 0.85], rgb2=[0.95, 0.97, 1.0])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]


#: The sun shines along this direction, from this height above the robot.
SUN_DIR = (0.3, 0.2, -1.0)
SUN_HEIGHT = 4.0


def add_sun(spec: mujoco.MjSpec, plan: BodyPlan, start: list[float],
         drawing: bool = False) -> None:
    """A directional light that follows the robot's centre of mass (its direction fixed).

    Directional, not spot: a spot light's shadow map spreads over its whole cone and, on big
    (stairs) floors, left the software renderer's shadows speckled; a directional one renders
    cleanly. Its shadow map covers a square around the light's axis, so the axis is
    aimed at the robot and follows it: away from that square the floor shadows itself in
    speckles (shadow acne), and a robot that walked out of it would lose its shadow. A light
    never touches the physics.

    A drawing model's links are all children of the world, so there the light hangs on the
    world body, whose subtree centre of mass is the robot's: it lies where the physics
    model's does (same offset from the centre of mass at ``qpos0``).
    """
    root = next(link for link in plan.links if link.parent is None)
    d = np.array(SUN_DIR)
    offset = d * (SUN_HEIGHT / d[2])  # from the robot up the beam to SUN_HEIGHT
    if drawing:
        spec.worldbody.add_light(name="sun", pos=(offset + start).tolist(), dir=d.tolist(),
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                                 mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, castshadow=True)
        return
    # The root body's frame may be turned (link.quat): give pos and dir in that frame.
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.array(root.quat, dtype=float))
    pos, direction = np.zeros(3), np.zeros(3)
    mujoco.mju_rotVecQuat(pos, offset, inv)
    mujoco.mju_rotVecQuat(direction, d, inv)
    spec.body(root.name).add_light(name="sun", pos=pos.tolist(), dir=direction.tolist(),
                                   type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                                   mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, castshadow=True)


def hfield_material(spec: mujoco.MjSpec, hf: Heightfield) -> None:
    # A checkerboard in the field's colour, 10 cm squares like the floor's: a plain colour
    # shows neither slope nor distance in a video. (On a height field a texrepeat of 10 gives
    # 10 cm squares, where the floor plane needs 5: checked on a rendered still.)
    rgb = np.asarray(hf.rgba[:3])
    tex = spec.add_texture(name="hfield_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=(rgb * 1.08).clip(0, 1).tolist(),
                           rgb2=(rgb * 0.92).clip(0, 1).tolist(),
                           mark=mujoco.mjtMark.mjMARK_EDGE,
                           markrgb=(rgb * 0.75).clip(0, 1).tolist())
    mat = spec.add_material(name="hfield", texrepeat=[10, 10], texuniform=True,
                            rgba=[1.0, 1.0, 1.0, hf.rgba[3]])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
