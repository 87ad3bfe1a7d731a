"""Links' velocity damping (Bullet's multibody damping) as MuJoCo's ellipsoid fluid forces.

A link's ``velocity_damping`` k (Bullet's ``-m k (1 + |v|) v`` and ``-I k (1 + |ω|) ω`` per
link) is carried by MuJoCo's ellipsoid fluid model, the only per-body velocity-dependent
force MuJoCo has (see :func:`fluid_damping_interaction`): the linear half of the force is
Bullet's exactly, of the torque the same order, the quadratic half is left out; the world
then has a fluid (``option.viscosity``), which no plan without damping gets.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..plan import BodyPlan, Geom

#: The fluid that carries links' velocity damping: a viscosity of 1 (the per-geom
#: interaction coefficient then scales each geom's force to its link's mass) and no
#: density, so no quadratic drag and no added mass.
DAMPING_VISCOSITY = 1.0
#: The interaction coefficient of an undamped geom in a damped world: it must be > 0
#: (0 would hand its body to the inertia-box model, which no coefficient scales).
UNDAMPED_INTERACTION = 1e-300


def geom_semiaxes(g: Geom) -> tuple[float, float, float]:
    """The semi-axes of the ellipsoid MuJoCo's fluid model gives a geom
    (``mju_geomSemiAxes``)."""
    s = g.size
    if g.kind == "sphere":
        return (s[0], s[0], s[0])
    if g.kind == "capsule":
        return (s[0], s[0], s[1] + s[0])
    if g.kind == "cylinder":
        return (s[0], s[0], s[1])
    return (s[0], s[1], s[2])


def fluid_damping_interaction(g: Geom, mass: float, k: float) -> float:
    """The ellipsoid-model interaction coefficient of one geom carrying ``mass`` of a link
    with velocity damping ``k``.

    MuJoCo's ellipsoid model in a fluid of viscosity μ and no density pushes a geom moving
    at ``v`` (its centre, its frame) with ``-c μ 3π D v`` and turns it with
    ``-c μ π D³ ω`` (``c`` the interaction coefficient, ``D`` = 2/3 of the semi-axes' sum).
    ``c μ 3π D = m k`` gives the linear half of Bullet's ``-m k (1 + |v|) v`` exactly; the
    torque is then ``-m k D² / 3 · ω``, isotropic, where Bullet's is ``-k I ω`` per
    principal axis (the same order for the framework's links). Bullet's quadratic half
    (``k |v| v``, ``k |ω| ω``) is left out: as the model's quadratic drag (density and
    drag coefficients) it made MuJoCo blow up on bodies whose tiny links spin fast
    (benchmarks/creature_mujoco_compat.py, docs/creatures.md).
    """
    if k <= 0:
        return UNDAMPED_INTERACTION
    d_eq = 2.0 / 3.0 * sum(geom_semiaxes(g))
    return mass * k / (DAMPING_VISCOSITY * 3.0 * math.pi * d_eq)


def add_fluid_damping(spec: mujoco.MjSpec, plan: BodyPlan) -> None:
    """Every link's ``velocity_damping`` as MuJoCo fluid forces on its geoms (the link's
    mass shared among them by volume, as :meth:`Link.mass_properties` shares it). A plan
    without damping leaves the world without a fluid."""
    if not any(lk.velocity_damping > 0 for lk in plan.links):
        return
    spec.option.viscosity = DAMPING_VISCOSITY
    for link in plan.links:
        vols = np.array([g.volume for g in link.geoms])
        for k, (g, share) in enumerate(zip(link.geoms, vols / vols.sum(), strict=True)):
            mg = spec.geom(f"{link.name}_g{k}" if not g.name else g.name)
            mg.fluid_ellipsoid = fluid_damping_interaction(g, link.mass * float(share),
                                                           link.velocity_damping)
            mg.fluid_coefs = [0.0] * 5
