"""Seed 001's evolved creatures: DNA (genes of 17 floats) decoded into a body plan and motors.

The seed (001_e0ca6cfaada6d886.txt, 4.2) builds each creature with the public coursework
framework's ``genome`` and ``creature`` modules, which write a URDF file for PyBullet. This
module decodes the same DNA into an engine-neutral :class:`~evobots.sim.plan.BodyPlan`, in
two modes (``docs/creatures.md`` tabulates every difference):

- ``compat`` reproduces the framework's body on PyBullet: every link a cylinder whatever
  its link-shape gene, of the decoded size however small, mass ``π r² l`` (a density of
  1 kg/m³; the mass gene is ignored), the inertia PyBullet computes for it (its convex
  mesh's padded bounding box, :func:`bullet_cylinder_inertia`; the URDF's 0.03 is ignored
  by ``loadURDF``), friction 0.25 (PyBullet's 0.5 of link and plane, multiplied), PyBullet's
  default link damping 0.04, revolute joints left unlimited (the framework writes lower
  3.1415 > upper -3.1415, and PyBullet then enforces no limit), axis x/y/z by the
  thresholds 0.33/0.66, velocity motors with force 5 N·m and target speeds of at most
  1 rad/s (the framework's ``force=5`` and motor outputs in [-1, 1]).
- ``default`` fixes what is physically wrong: mass from the mass gene, the link-shape gene
  honoured (cylinder, sphere or box by thirds), the joint-type gene honoured (below 0.5 a
  fixed joint, the branch the framework writes but never takes), joints limited to ±90° and
  driven by position servos with torque and speed limits.

In both modes the link frames are the framework's: a link's geom is centred on its frame
(URDF geometry without an origin), the joint sits at the child's frame origin, placed in the
parent's frame by ``xyz = joint-origin-xyz`` and ``rpy = (rpy-1 · sibling index, rpy-2,
rpy-3)``.

Decoding the DNA into links (the framework's ``genome_to_links`` and ``expandLinks``: one flat
link per gene, the recurrence expanded, links over ``max_links`` cut, bad values repaired) is
:mod:`evobots.robots.creature_dna`, whose names this module re-exports. In default mode link
sizes and masses are then raised to small minimums (``MIN_RADIUS``, ...), in compat only sizes
and masses of exactly 0, which no engine accepts. Every repair is reported in ``notes``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from ..genomes.creature import GENE_INDEX, GENE_SCALES
from ..sim.plan import Actuator, BodyPlan, Geom, Joint, Link, Sensor
from .creature_dna import (
    CreatureError,  # noqa: F401
    ExpandedLink,  # noqa: F401
    FlatLink,
    Repair,
    as_genes,  # noqa: F401
    decode_dna,
    expand_links,
    expanded_count,  # noqa: F401
    repair_dna,
)

Mode = Literal["compat", "default"]

#: Default mode's smallest radius and length (m): a gene near 0 gives a geom of (nearly)
#: zero size, which no engine simulates well.
MIN_RADIUS = 0.01
MIN_LENGTH = 0.02
#: Default mode's smallest link mass (kg).
MIN_MASS = 1e-3
#: Compat keeps the framework's sizes and its mass π r² l, however small; only a size or a
#: mass of exactly 0 (a gene of 0: MuJoCo rejects zero-size geoms and massless moving
#: bodies) is raised, to these.
COMPAT_MIN_SIZE = 1e-6
COMPAT_MIN_MASS = 1e-8
#: Compat's friction: the framework's links and plane both keep PyBullet's default lateral
#: friction 0.5, and Bullet multiplies the two bodies' coefficients (seed 001's framework,
#: ``Simulation.run_creature``: a ``GEOM_PLANE`` body and ``loadURDF`` with no flags).
COMPAT_FRICTION = 0.25
#: Compat's link damping: PyBullet's default btMultiBody linear and angular damping, which
#: the framework never changes (``Link.velocity_damping``).
COMPAT_DAMPING = 0.04
#: ``loadURDF`` without ``URDF_USE_IMPLICIT_CYLINDER`` makes each cylinder a convex mesh and
#: without ``URDF_USE_INERTIA_FROM_FILE`` gives the link the inertia of that mesh's bounding
#: box, padded by the collision margin: a solid box of 2r + 6 mm, 2r + 6 mm, l + 6 mm of
#: the link's mass (measured with PyBullet 3.2.7's getDynamicsInfo on the framework's URDF,
#: tests/test_mujoco_compat.py). The URDF's own 0.03 kg·m² is ignored.
BULLET_HULL_PAD = 0.006
#: The framework's motors: PyBullet VELOCITY_CONTROL, force 5, targets in [-1, 1] rad/s.
COMPAT_TORQUE = 5.0
COMPAT_SPEED = 1.0
#: Gain of the compat velocity servo (N·m·s/rad): PyBullet's velocity motor is a constraint
#: that reaches the target speed in one step when the force allows; 50 saturates the 5 N·m
#: at a 0.1 rad/s error, close to that. Backends should integrate it implicitly.
COMPAT_VELOCITY_GAIN = 50.0
#: The framework's limits, written swapped (lower 3.1415, upper -3.1415); here they only
#: scale targets, the joint is ``limited=False``.
COMPAT_RANGE = 3.1415
#: Default mode: hinges limited to ±90°, position servos.
DEFAULT_RANGE = math.pi / 2
DEFAULT_TORQUE = 20.0
DEFAULT_SPEED = 6.0
DEFAULT_KP = 100.0
#: Default mode's mass: the gene gives 0.1..2 kg for a link of ``MASS_REF_VOLUME`` m³ (a
#: cylinder of radius 0.25 m and length 0.5 m), scaled by the link's volume relative to it
#: within [0.25, 4], so big links weigh more while no link is weightless or immovable.
MASS_MIN, MASS_MAX = 0.1, 2.0
MASS_REF_VOLUME = 0.1
MASS_FACTOR = (0.25, 4.0)
#: Motor updates per second: the framework updates motors every 24 of PyBullet's 240 Hz
#: steps, and the phase advances by ``control-freq`` radians per update.
UPDATE_DT = 24 / 240
#: Rows of this many colours tell genes apart in a rendering.
PALETTE = (
    (0.85, 0.37, 0.01, 1.0), (0.46, 0.44, 0.70, 1.0), (0.11, 0.62, 0.47, 1.0),
    (0.91, 0.16, 0.54, 1.0), (0.40, 0.65, 0.12, 1.0), (0.90, 0.67, 0.01, 1.0),
    (0.65, 0.46, 0.11, 1.0), (0.40, 0.40, 0.40, 1.0),
)

_I = GENE_INDEX


# --------------------------------------------------------------------------- motors
@dataclass(frozen=True, eq=False)
class Motors:
    """One creature's motor parameters, one entry per hinge (in the plan's hinge order).

    ``pulse``: the waveform gene is at most 0.5 (a square wave, else a sine). ``amp``: the
    framework's amplitude (control-amp × 0.25), which its motors store but never use.
    ``freq``: phase advance per motor update (rad). ``gain``: what the wave is multiplied by
    to give the servo target in [-1, 1]: 1 in compat mode (the framework outputs the bare
    wave as a target speed in rad/s), the control-amp gene (amp / 0.25) in default mode (a
    fraction of the joint's range).
    """

    joints: tuple[str, ...]
    pulse: np.ndarray
    amp: np.ndarray
    freq: np.ndarray
    gain: np.ndarray
    mode: Mode
    update_dt: float = UPDATE_DT

    @property
    def n(self) -> int:
        return len(self.joints)


# --------------------------------------------------------------------------- body plan
def rpy_quat(rpy: np.ndarray) -> np.ndarray:
    """``(n, 4)`` (w, x, y, z) quaternions of URDF roll-pitch-yaw angles ``(n, 3)``: fixed
    axes, R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    h = 0.5 * np.asarray(rpy, dtype=np.float64)
    cr, cp, cy = np.cos(h).T
    sr, sp, sy = np.sin(h).T
    return np.stack([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ], axis=1)


def _axis(gene: float) -> tuple[float, float, float]:
    if gene <= 0.33:
        return (1.0, 0.0, 0.0)
    if gene <= 0.66:
        return (0.0, 1.0, 0.0)
    return (0.0, 0.0, 1.0)


def _geom(lk: FlatLink, mode: Mode, rgba: tuple[float, float, float, float],
          name: str) -> Geom:
    if mode == "compat":
        # The framework's cylinder as written (a size of exactly 0 excepted).
        r = lk.radius if lk.radius > 0 else COMPAT_MIN_SIZE
        half = 0.5 * (lk.length if lk.length > 0 else COMPAT_MIN_SIZE)
        return Geom("cylinder", (r, half), rgba=rgba, friction=COMPAT_FRICTION, name=name)
    r = max(lk.radius, MIN_RADIUS)
    half = 0.5 * max(lk.length, MIN_LENGTH)
    if lk.shape < 1 / 3:
        return Geom("cylinder", (r, half), rgba=rgba, name=name)
    if lk.shape < 2 / 3:
        return Geom("sphere", (r,), rgba=rgba, name=name)
    return Geom("box", (r, r, half), rgba=rgba, name=name)


def _mass(lk: FlatLink, geom: Geom, mode: Mode) -> float:
    if mode == "compat":
        # The framework's π r² l, with its operand order (robots/framework.py).
        return max(math.pi * (lk.radius * lk.radius) * lk.length, COMPAT_MIN_MASS)
    factor = min(max(geom.volume / MASS_REF_VOLUME, MASS_FACTOR[0]), MASS_FACTOR[1])
    return max((MASS_MIN + (MASS_MAX - MASS_MIN) * lk.mass) * factor, MIN_MASS)


def bullet_cylinder_inertia(radius: float, length: float, mass: float
                            ) -> tuple[float, float, float]:
    """The diagonal inertia PyBullet gives a URDF cylinder link loaded as a convex mesh
    (:data:`BULLET_HULL_PAD`): a box of 2r + pad, 2r + pad, l + pad, axis along z."""
    a = 2.0 * radius + BULLET_HULL_PAD
    c = length + BULLET_HULL_PAD
    side = mass / 12.0 * (a * a + c * c)
    return (side, side, mass / 12.0 * (2.0 * a * a))


def creature_plan(
    dna: np.ndarray | Sequence[Sequence[float]],
    mode: Mode = "compat",
    max_links: int = 64,
    *,
    repair: Repair = "clip",
    name: str = "creature",
    torque_limit: float | None = None,
    speed_limit: float | None = None,
    kp: float | None = None,
    update_dt: float = UPDATE_DT,
    scales: np.ndarray | None = None,
) -> tuple[BodyPlan, Motors, list[str]]:
    """``(plan, motors, notes)`` of one creature's DNA (``(k, 17)`` genes or a flat genome
    row). ``notes`` lists every repair (clipped values, raised sizes, links dropped by the
    cap). ``torque_limit``, ``speed_limit`` and ``kp`` override the mode's servo (compat:
    velocity servo 5 N·m, 1 rad/s; default: position servo 20 N·m, 6 rad/s, kp 100).
    ``scales``: the gene spec's 17 scales (the common spec by default)."""
    if mode not in ("compat", "default"):
        raise ValueError(f"unknown creature mode {mode!r}")
    genes, notes = repair_dna(dna, repair)
    flat = decode_dna(genes, scales)
    links, total = expand_links(flat, max_links)
    if total > len(links):
        notes.append(f"{total} links after recurrence, more than max_links = {max_links}: "
                     f"kept the first {len(links)} breadth-first, dropped the "
                     f"{total - len(links)} deepest")
    compat = mode == "compat"
    if torque_limit is None:
        torque_limit = COMPAT_TORQUE if compat else DEFAULT_TORQUE
    if speed_limit is None:
        speed_limit = COMPAT_SPEED if compat else DEFAULT_SPEED
    if kp is None:
        kp = COMPAT_VELOCITY_GAIN if compat else DEFAULT_KP
    span = COMPAT_RANGE if compat else DEFAULT_RANGE

    rpy = np.array([flat[e.gene].rpy for e in links])
    rpy[:, 0] *= np.array([e.sibling for e in links])
    quats = rpy_quat(rpy)
    least = ({"radius": COMPAT_MIN_SIZE, "length": COMPAT_MIN_SIZE, "mass": COMPAT_MIN_MASS}
             if compat else {"radius": MIN_RADIUS, "length": MIN_LENGTH, "mass": MIN_MASS})
    raised = {"radius": 0, "length": 0, "mass": 0}
    out: list[Link] = []
    hinge_genes: list[int] = []
    joint_names: list[str] = []
    for i, e in enumerate(links):
        lk = flat[e.gene]
        if compat:  # only exact zeros are raised
            raised["radius"] += lk.radius <= 0
            raised["length"] += lk.length <= 0
        else:
            raised["radius"] += lk.radius < MIN_RADIUS
            raised["length"] += lk.length < MIN_LENGTH
        geom = _geom(lk, mode, PALETTE[e.gene % len(PALETTE)], e.name)
        mass = _mass(lk, geom, mode)
        raised["mass"] += mass == least["mass"]
        # Compat: PyBullet's inertia of the framework's link and its default damping.
        extra: dict[str, Any] = {} if not compat else {
            "inertia": bullet_cylinder_inertia(lk.radius, lk.length, mass),
            "velocity_damping": COMPAT_DAMPING}
        if e.parent is None:
            out.append(Link(e.name, mass, (geom,), **extra))
            continue
        parent = links[e.parent].name
        fixed = not compat and lk.joint_type < 0.5
        joint = Joint(f"{e.name}_to_{parent}", _axis(lk.axis), -span, span,
                      kind="fixed" if fixed else "hinge", limited=not compat)
        q = quats[i].tolist()
        out.append(Link(e.name, mass, (geom,), parent=parent, pos=lk.xyz,
                        quat=(q[0], q[1], q[2], q[3]), joint=joint, **extra))
        if not fixed:
            hinge_genes.append(e.gene)
            joint_names.append(joint.name)
    for what, count in raised.items():
        if count:
            notes.append(f"{count} link(s) with {what} raised to the minimum "
                         f"{least[what]:g}")
    actuators = tuple(
        Actuator(f"motor_{j}", j, kp=kp, torque_limit=torque_limit, speed_limit=speed_limit,
                 mode="velocity" if compat else "position")
        for j in joint_names
    )
    plan = BodyPlan(name, tuple(out), actuators, meta={
        "source": "seed 001 creature DNA", "mode": mode, "genes": len(genes),
        "links_after_recurrence": total, "links": len(out), "notes": list(notes),
    })
    hg = np.array(hinge_genes, dtype=np.int64)
    amp = np.array([flat[g].amp for g in hinge_genes])
    motors = Motors(
        joints=tuple(joint_names),
        pulse=np.array([flat[g].waveform <= 0.5 for g in hinge_genes], dtype=bool),
        amp=amp,
        freq=np.array([flat[g].freq for g in hinge_genes]),
        gain=np.ones(hg.size) if compat else amp / (
            GENE_SCALES if scales is None else scales)[_I["control-amp"]],
        mode=mode,
        update_dt=update_dt,
    )
    return plan, motors, notes


# ---------------------------------------------------------------------------- brains
#: How far (m) beyond a link's geom its touch sensor reaches.
TOUCH_MARGIN = 0.005
#: The root's tilt sensors: its x axis (pitch) and y axis (roll).
TILTS = (("root_pitch", (1.0, 0.0, 0.0)), ("root_roll", (0.0, 1.0, 0.0)))


def sensed(plan: BodyPlan) -> BodyPlan:
    """The creature with what a brain reads (:mod:`evobots.controllers.joint_brain`): every
    hinge's angle and speed, a touch sensor around every link's geom, and the root's tilt."""
    sensors: list[Sensor] = []
    for j in plan.hinges:
        sensors += [Sensor(f"{j.name}_angle", "joint_angle", j.name),
                    Sensor(f"{j.name}_speed", "joint_speed", j.name)]
    for lk in plan.links:
        g = lk.geoms[0]
        sensors.append(Sensor(f"{lk.name}_touch", "touch", lk.name, pos=g.pos,
                              size=g.bounding_radius + TOUCH_MARGIN))
    sensors += [Sensor(name, "tilt", plan.root.name, direction=axis) for name, axis in TILTS]
    return replace(plan, sensors=(*plan.sensors, *sensors))


def brain_wiring(plan: BodyPlan) -> np.ndarray:
    """``(J, 7)``: for each servo's joint, the positions in :func:`sensed`'s sensor vector
    of its angle, speed, parent joint's angle and speed (the nearest hinge towards the root;
    -1 on the root), its link's touch and the root's pitch and roll: the sensed inputs of
    :data:`evobots.controllers.joint_brain.BRAIN_INPUTS`."""
    names = [s.name for s in plan.control_sensors()]
    col = {n: i for i, n in enumerate(names)}
    link_of = {lk.joint.name: lk for lk in plan.links if lk.joint is not None}
    by_name = {lk.name: lk for lk in plan.links}

    def parent_hinge(lk: Link) -> str | None:
        up = by_name.get(lk.parent) if lk.parent is not None else None
        while up is not None:
            if up.joint is not None and up.joint.kind == "hinge":
                return up.joint.name
            up = by_name.get(up.parent) if up.parent is not None else None
        return None

    rows = []
    for a in plan.actuators:
        lk = link_of[a.joint]
        parent = parent_hinge(lk)
        rows.append([col[f"{a.joint}_angle"], col[f"{a.joint}_speed"],
                     col[f"{parent}_angle"] if parent else -1,
                     col[f"{parent}_speed"] if parent else -1,
                     col[f"{lk.name}_touch"], col[TILTS[0][0]], col[TILTS[1][0]]])
    return np.array(rows, dtype=np.int64).reshape(len(plan.actuators), 7)
