"""The thesis quadruped (seed 002, section 3.1) as an engine-neutral body plan.

Four legs with two joints each (hip and knee) plus one central joint between the front and
back halves of the body: nine position servos. Frame: x forward, y left, z up; the root link
``torso`` is the front half, its origin on the central joint's axis.

Every number and where it comes from
------------------------------------
Servos (all nine): Dynamixel AX-12A class. The thesis's robot is an existing robot of the
Cornell Creative Machines Lab (3.1), most likely their QuadraTot, which is built from nine
AX-12+ servos: stall torque about 1.5 N·m, no-load speed about 6 rad/s.

- stall torque 1.5 N·m: AX-12A datasheet (ROBOTIS e-manual), 12 V.
- no-load speed 6.0 rad/s: datasheet 59 rpm = 6.2 rad/s at 12 V, rounded down. Modelled as
  back-EMF damping stall/no-load = 0.25 N·m·s/rad on the joint, so the torque available
  falls linearly with speed (a DC motor's torque-speed line) and a saturated servo turns at
  most 6 rad/s (tests/test_plan.py checks both ends of the line).
- position gain kp 9 N·m/rad: AX-12A default compliance (margin 1, slope 32 steps of 0.29°)
  reaches full torque about 9.3° = 0.16 rad from the goal: 1.5 / 0.16 ≈ 9.
- armature 0.003 kg·m²: the motor's rotor inertia reflected through the 254:1 gearbox
  (datasheet ratio); a 130-size motor rotor is about 5e-8 kg·m², × 254² ≈ 3e-3. An estimate.
- mass 54.6 g per servo (datasheet), 32 × 50 × 40 mm.

Joint limits: thesis Figure 3.2 ("how they are limited") is an image missing from the text,
so the limits are inferred from what the text says the joints can and cannot do:

- legs move fore and aft in vertical planes: "one of the legs can now move horizontally due
  to the permanent twist of the central joint" (4.5.2) only makes sense if leg joints swing in
  the sagittal plane and the central joint twists about the body's long axis; gaits are
  "pulling with two front legs" and "lifting diagonal legs" (3.1.3, 4.3.2). So hip and knee
  axes point sideways (y) and the central joint's axis along the body (x).
- "The joints of the robot are rather limited" (3.1.1), "limited in how far they can move
  and how fast" (3.1.3): hips ±45° about straight down (0 = thigh vertical; legs can point
  "almost directly down", 4.3.2); knees bend one way only, 0° (shin in line with the thigh)
  to 90°; the central twist ±30°. Target 0 is mid-range: hips straight down, knees at 45°,
  the spine level, which is the pose the robot settles in.
- which way the knees bend: the rear shins swing backwards (knee pointing forwards), the
  front ones forwards (``mirror_front_knees = True``, the default), so the feet splay fore
  and aft and front and rear legs mirror each other. The Cornell robot (most likely the
  QuadraTot) is built symmetric front to back, each leg a copy of the others turned about
  the body's centre, which makes front and rear legs mirror images; and statics decide it:
  with all four knees bending the same way the feet at mid-range stand 2.7 cm ahead of and
  13.3 cm behind the centre of mass, so each front foot would carry 3.2 N and each rear foot
  0.6 N of the robot's 7.6 N, while mirrored each carries 1.9 N (tests/test_plan.py).
  A mirrored knee turns about -y, so on every leg target +1 is the most bent knee and the
  knee angle sensors read alike. ``mirror_front_knees = False`` builds the all-same-way
  robot.

Body (a small 3-D printed robot; masses are servo masses plus printed parts):

- each body half 9 × 12 × 4.4 cm, 1 cm apart at the central joint; front half 0.20 kg (two hip
  servos 109 g, the central servo 55 g, ~40 g PLA), back half 0.16 kg (two hip servos, PLA).
- a 6 × 6 × 1.6 cm cover on top of the front half just ahead of the central joint carries the
  anti-cheat touch sensor, "a sensor above the central joint" (4.4.1).
- hips 8 cm fore/aft of the central joint and 8.5 cm to each side (the hip servo on the
  body's side); thigh = the knee servo and its bracket, 6 cm hip to knee, 75 g; shin = a
  printed strut, 7.5 cm knee to foot, 30 g, ending in a rubber foot capsule (r 1.2 cm,
  4 cm wide, its axis sideways). Settled at mid-range the torso's centre stands 12.4 cm
  and the top of the cover 16 cm above the ground; total mass 0.78 kg.
- inertia is not set by hand: each link's mass is spread uniformly over its geoms and the
  tensor computed from their shapes (:meth:`evobots.sim.plan.Link.mass_properties`).

Friction (coefficients of sliding friction against the floor and obstacles):

- feet 0.9: rubber on a hard floor (0.7–1.0); the thesis's "new physics" increased the
  friction between legs and ground (4.3.1).
- everything else 0.35: PLA on a hard floor (0.3–0.4).
- optional anisotropic feet (``foot_friction_lateral``): a different coefficient for
  sliding sideways, along the foot capsule's axis, as the thesis's "anisotropic friction
  material" on the legs (4.3.1).

Sensors (3.1.2): the angles of the 8 leg joints (none on the central joint, as in the
thesis), scaled to -1..1 over each range; a touch sensor at each foot tip (0/1: any contact
within 2.4 cm of the foot's centre); two horizontal distance rays from the middle of the
front face, 30° apart (±15° from straight ahead), range 5 m scaled to 0..1 (the thesis's
0..500 scaled to 0.00..1.00); and the anti-cheat touch sensor on the back (any contact
within 4.5 cm of the cover's centre), read only by the fitness (4.4.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..sim.plan import Actuator, BodyPlan, Geom, Joint, Link, Sensor, axis_angle_quat

LEGS = ("FL", "FR", "RL", "RR")
#: Actuated joints in controller-output order: the 8 leg joints, then the central joint.
JOINTS = tuple(f"{leg}_{part}" for leg in LEGS for part in ("hip", "knee")) + ("spine",)

#: Couplings of the legs (``controller.symmetry``; seed 002, 5.1.1 and 5.2.1: Miikkulainen
#: grouped legs into trot, canter and bound to force symmetry): per coupling, each follower
#: leg as (follower, leader, phase offset in cycles). A follower's joints move as its
#: leader's, the offset later; the spine stays free.
LEG_COUPLINGS: dict[str, tuple[tuple[str, str, float], ...]] = {
    "trot": (("RR", "FL", 0.0), ("FR", "FL", 0.5), ("RL", "FL", 0.5)),
    "pace": (("RL", "FL", 0.0), ("FR", "FL", 0.5), ("RR", "FL", 0.5)),
    "bound": (("FR", "FL", 0.0), ("RL", "FL", 0.5), ("RR", "FL", 0.5)),
    "mirror": (("FR", "FL", 0.5), ("RR", "RL", 0.5)),
}


def joint_couplings(outputs: tuple[str, ...]) -> dict[str, tuple[tuple[int, int, float], ...]]:
    """:data:`LEG_COUPLINGS` as (follower, leader, phase) positions in ``outputs``, the
    controller's joint names, for the couplings whose legs are all there."""
    out = {}
    for name, legs in LEG_COUPLINGS.items():
        rows = [(outputs.index(f"{f}_{part}"), outputs.index(f"{lead}_{part}"), phase)
                for f, lead, phase in legs for part in ("hip", "knee")
                if f"{f}_{part}" in outputs and f"{lead}_{part}" in outputs]
        if len(rows) == 2 * len(legs):
            out[name] = tuple(rows)
    return out


SERVO_MASS = 0.0546
BODY_RGBA = (0.92, 0.92, 0.88, 1.0)
REAR_RGBA = (0.85, 0.88, 0.95, 1.0)
SERVO_RGBA = (0.18, 0.18, 0.2, 1.0)
SHIN_RGBA = (0.95, 0.55, 0.15, 1.0)
FOOT_RGBA = (0.1, 0.1, 0.1, 1.0)
COVER_RGBA = (0.85, 0.15, 0.15, 1.0)


@dataclass(frozen=True)
class QuadrupedOptions:
    stall_torque: float = 1.5
    no_load_speed: float = 6.0
    kp: float = 9.0
    armature: float = 0.003
    hip_limit_deg: float = 45.0
    knee_lower_deg: float = 0.0
    knee_upper_deg: float = 90.0
    #: Front knees bend the other way from the rear ones (feet splay fore and aft; the
    #: symmetric robot). False: all four bend the same way (front-heavy standing).
    mirror_front_knees: bool = True
    spine_limit_deg: float = 30.0
    foot_friction: float = 0.9
    foot_friction_lateral: float | None = None
    body_friction: float = 0.35
    ray_range: float = 5.0
    ray_angle_deg: float = 30.0


# Geometry (metres).
HALF_X, HALF_Y, HALF_Z = 0.045, 0.06, 0.022
GAP = 0.005  # each half starts this far from the central joint
HIP_X, HIP_Y = 0.08, 0.085
THIGH = 0.06
SHIN = 0.075
FOOT_R, FOOT_HALF = 0.012, 0.008
SIDEWAYS = axis_angle_quat((1.0, 0.0, 0.0), math.pi / 2)  # local z onto -y


def quadruped_plan(o: QuadrupedOptions | None = None) -> BodyPlan:
    """The thesis robot with options ``o`` (defaults: the numbers in the module docstring)."""
    o = o or QuadrupedOptions()
    rad = math.radians
    bf = o.body_friction
    torso = Link(
        "torso", 0.20,
        (
            Geom("box", (HALF_X, HALF_Y, HALF_Z), (GAP + HALF_X, 0.0, 0.0), rgba=BODY_RGBA,
                 friction=bf, name="torso_shell"),
            Geom("box", (0.03, 0.03, 0.008), (0.04, 0.0, HALF_Z + 0.008), rgba=COVER_RGBA,
                 friction=bf, name="back_cover"),
        ),
    )
    rear = Link(
        "rear", 0.16,
        (Geom("box", (HALF_X, HALF_Y, HALF_Z), (-GAP - HALF_X, 0.0, 0.0), rgba=REAR_RGBA,
              friction=bf, name="rear_shell"),),
        parent="torso",
        joint=Joint("spine", (1.0, 0.0, 0.0), -rad(o.spine_limit_deg), rad(o.spine_limit_deg),
                    armature=o.armature),
    )
    links = [torso, rear]
    for leg in LEGS:
        sx = 1.0 if leg[0] == "F" else -1.0
        sy = 1.0 if leg[1] == "L" else -1.0
        # Mirrored knees turn about -y, so the same range and the same target mean the same
        # bend on every leg (+1 = most bent), and the angle sensors read alike.
        knee_axis = (0.0, -1.0, 0.0) if o.mirror_front_knees and sx > 0 else (0.0, 1.0, 0.0)
        links.append(Link(
            f"{leg}_thigh", SERVO_MASS + 0.02,
            (Geom("box", (0.019, 0.016, 0.025), (0.0, 0.0, -0.032), rgba=SERVO_RGBA,
                  friction=bf),),
            parent="torso" if sx > 0 else "rear",
            pos=(sx * HIP_X, sy * HIP_Y, 0.0),
            joint=Joint(f"{leg}_hip", (0.0, 1.0, 0.0), -rad(o.hip_limit_deg),
                        rad(o.hip_limit_deg), armature=o.armature),
        ))
        links.append(Link(
            f"{leg}_shin", 0.03,
            (
                Geom("capsule", (0.009, (SHIN - FOOT_R) / 2), (0.0, 0.0, -(SHIN - FOOT_R) / 2),
                     rgba=SHIN_RGBA, friction=bf),
                Geom("capsule", (FOOT_R, FOOT_HALF), (0.0, 0.0, -SHIN), quat=SIDEWAYS,
                     rgba=FOOT_RGBA, friction=o.foot_friction,
                     friction_along=o.foot_friction_lateral, name=f"{leg}_foot"),
            ),
            parent=f"{leg}_thigh",
            pos=(0.0, 0.0, -THIGH),
            joint=Joint(f"{leg}_knee", knee_axis, rad(o.knee_lower_deg), rad(o.knee_upper_deg),
                        armature=o.armature),
        ))
    actuators = tuple(
        Actuator(f"{j}_servo", j, o.kp, o.stall_torque, o.no_load_speed) for j in JOINTS
    )
    half = rad(o.ray_angle_deg) / 2
    front = (GAP + 2 * HALF_X + 0.002, 0.0, 0.0)
    sensors = (
        *(Sensor(f"{j}_angle", "joint_angle", j) for j in JOINTS[:8]),
        *(Sensor(f"{leg}_touch", "touch", f"{leg}_shin", pos=(0.0, 0.0, -SHIN),
                 size=FOOT_R + FOOT_HALF + 0.004) for leg in LEGS),
        Sensor("ray_left", "range", "torso", pos=front,
               direction=(math.cos(half), math.sin(half), 0.0), max_range=o.ray_range),
        Sensor("ray_right", "range", "torso", pos=front,
               direction=(math.cos(half), -math.sin(half), 0.0), max_range=o.ray_range),
        Sensor("back", "touch", "torso", pos=(0.04, 0.0, HALF_Z + 0.012), size=0.045,
               role="cheat"),
    )
    return BodyPlan("quadruped", tuple(links), actuators, sensors,
                    feet=tuple(f"{leg}_shin" for leg in LEGS),
                    meta={"source": "seed 002 section 3.1; see evobots.robots.quadruped"})


# ---------------------------------------------------------------------------- evolved sensors
#: The distance rays whose mount and aim can evolve, and the feet whose touch sensor may go.
RAYS = ("ray_left", "ray_right")
#: Each ray's genes, in order: where on the torso's front face (across, up) and its aim.
RAY_GENES = ("mount_y", "mount_z", "yaw", "pitch")


@dataclass(frozen=True)
class SensorMorphology:
    """Where evolved sensors may go (seed 002, 5.2.3): each ray's mount anywhere on the
    torso's front face and its aim within ``yaw_deg`` (left of straight ahead positive) and
    ``pitch_deg`` (up positive); each gene one of ``levels`` evenly spaced values. With
    ``touch``, each foot's touch sensor is a gene too: there or not."""

    levels: int = 32
    yaw_deg: tuple[float, float] = (-90.0, 90.0)
    pitch_deg: tuple[float, float] = (-45.0, 15.0)
    touch: bool = True

    @property
    def alphabet(self) -> tuple[int, ...]:
        """The genes' sizes: each ray's four, then a bit per foot."""
        return (self.levels,) * (len(RAYS) * len(RAY_GENES)) + ((2,) * len(LEGS)
                                                                 if self.touch else ())

    def at(self, gene: int, span: tuple[float, float]) -> float:
        return span[0] + (span[1] - span[0]) * gene / (self.levels - 1)

    def placed(self, plan: BodyPlan, genes: list[int] | tuple[int, ...]) -> BodyPlan:
        """``plan`` with its rays mounted and aimed as ``genes`` say, and only the feet's
        touch sensors they keep."""
        k = len(RAY_GENES)
        sensors = []
        for s in plan.sensors:
            if s.name in RAYS:
                y, z, yaw, pitch = genes[RAYS.index(s.name) * k:][:k]
                a = math.radians(self.at(yaw, self.yaw_deg))
                b = math.radians(self.at(pitch, self.pitch_deg))
                s = replace(s, pos=(s.pos[0], self.at(y, (-HALF_Y, HALF_Y)),
                                    self.at(z, (-HALF_Z, HALF_Z))),
                            direction=(math.cos(b) * math.cos(a), math.cos(b) * math.sin(a),
                                       math.sin(b)))
            elif self.touch and s.name in TOUCHES:
                if not genes[len(RAYS) * k + TOUCHES.index(s.name)]:
                    continue
            sensors.append(s)
        return replace(plan, sensors=tuple(sensors))

    def describe(self, plan: BodyPlan) -> str:
        """Where a placed plan's sensors are, in a line (for exported code)."""
        words = []
        for s in plan.sensors:
            if s.name in RAYS:
                d = s.direction
                yaw = math.degrees(math.atan2(d[1], d[0]))
                pitch = math.degrees(math.asin(max(-1.0, min(1.0, d[2]))))
                words.append(f"{s.name} at ({s.pos[0]:.3f}, {s.pos[1]:.3f}, {s.pos[2]:.3f}) m "
                             f"yaw {yaw:.0f} pitch {pitch:.0f} deg")
        kept = [s.name.removesuffix("_touch") for s in plan.sensors if s.name in TOUCHES]
        if len(kept) < len(TOUCHES):
            words.append(f"touch sensors on {', '.join(kept) or 'no foot'} only (the "
                         "others' inputs read 0)")
        return "; ".join(words)


#: The feet's touch sensors, as quadruped_plan names them.
TOUCHES = tuple(f"{leg}_touch" for leg in LEGS)
