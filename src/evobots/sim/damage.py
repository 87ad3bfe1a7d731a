"""Damage to a robot, as data: a body plan in, the damaged plan out, for either engine.

Cully et al. 2015 broke a hexapod's legs and motors and let it find a gait that still
worked; here a damage is a small frozen record, parsed from a spec string, applied to a
:class:`~evobots.sim.plan.BodyPlan` by a pure function. The controller's inputs and outputs
never change (a missing leg keeps its knee servo, which now turns a stump), so a gait
evolved on the whole robot runs on the damaged one as it is.

Specs, joined by commas (``"missing:FL,weak:RR_hip=0.3"``):

- ``locked:JOINT``: the servo is stuck at target 0, its mid-range (``spine-locked``: the
  spine's);
- ``weak:JOINT=F``: the servo gives a fraction F of its torque;
- ``short:LEG``: the lower leg (and its mass) halved;
- ``missing:LEG``: the lower leg removed at the knee, a small stump left;
- ``friction=F``: slippery ground, every contact's friction F (the ground's friction is the
  robot's geoms', so this is a change of the world made on the plan).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from .plan import JOINT_SENSORS, Actuator, BodyPlan, Geom, Link, Sensor

DamageKind = Literal["locked", "weak", "short", "missing", "friction"]
KINDS: tuple[str, ...] = ("locked", "weak", "short", "missing", "friction")
#: The stump left where a lower leg was: a sphere of this radius (m) and mass (kg).
STUMP_RADIUS, STUMP_MASS = 0.011, 0.002


class DamageError(ValueError):
    """A damage spec that names nothing of the robot (the message says what it has)."""


@dataclass(frozen=True)
class Damage:
    """One damage: ``kind``, its ``target`` (a joint or a lower-leg link; "" for friction)
    and ``value`` (the torque fraction, the length fraction, the friction)."""

    kind: DamageKind
    target: str = ""
    value: float = 0.0
    #: The part as the spec named it (a leg, "FL"), where that is not the target.
    part: str = ""

    @property
    def spec(self) -> str:
        """The spec this damage is written as."""
        if self.kind == "friction":
            return f"friction={self.value:g}"
        if self.kind == "weak":
            return f"weak:{self.target}={self.value:g}"
        return f"{self.kind}:{self.part or self.target}"


def parse(spec: str, plan: BodyPlan, legs: dict[str, str]) -> tuple[Damage, ...]:
    """The damages of ``spec`` on ``plan``; ``legs``: leg name -> its lower-leg link (the
    quadruped's ``FL`` -> ``FL_shin``). A :class:`DamageError` names the part that is not
    there and what is."""
    joints = [a.joint for a in plan.actuators]
    out: list[Damage] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        if part == "spine-locked":
            part = "locked:spine"
        if part.startswith("friction="):
            value = _number(part, part.partition("=")[2])
            if not 0 <= value <= 10:
                raise DamageError(f"{part}: the friction must be between 0 and 10")
            out.append(Damage("friction", "", value))
            continue
        kind, sep, rest = part.partition(":")
        if not sep or kind not in KINDS:
            raise DamageError(f"{part!r}: not a damage (locked:JOINT, weak:JOINT=F, short:LEG, "
                              "missing:LEG, spine-locked, friction=F)")
        if kind in ("locked", "weak"):
            joint, eq, raw = rest.partition("=")
            if joint not in joints:
                raise DamageError(f"{part}: no servo on joint {joint!r} (the robot's: "
                                  f"{', '.join(joints)})")
            if kind == "weak":
                if not eq:
                    raise DamageError(f"{part}: give the torque left, as weak:{joint}=0.3")
                value = _number(part, raw)
                if not 0 < value <= 1:
                    raise DamageError(f"{part}: the torque fraction must be in (0, 1]")
                out.append(Damage("weak", joint, value))
            elif eq:
                raise DamageError(f"{part}: locked takes no value")
            else:
                out.append(Damage("locked", joint))
        else:
            if rest not in legs:
                raise DamageError(f"{part}: no leg {rest!r} (the robot's: {', '.join(legs)})")
            out.append(Damage(kind, legs[rest], 0.5 if kind == "short" else 0.0,  # type: ignore[arg-type]
                              part=rest))
    if not out:
        raise DamageError("no damage given")
    return tuple(out)


def _number(part: str, raw: str) -> float:
    try:
        return float(raw)
    except ValueError:
        raise DamageError(f"{part}: {raw!r} is not a number") from None


def apply(plan: BodyPlan, damages: tuple[Damage, ...]) -> BodyPlan:
    """``plan`` with every damage done to it, in order."""
    for d in damages:
        plan = _apply_one(plan, d)
    meta = dict(plan.meta)
    meta["damage"] = ",".join(d.spec for d in damages)
    return replace(plan, meta=meta)


def _apply_one(plan: BodyPlan, d: Damage) -> BodyPlan:
    if d.kind in ("locked", "weak"):
        def servo(a: Actuator) -> Actuator:
            if a.joint != d.target:
                return a
            if d.kind == "locked":
                return replace(a, locked=True)
            return replace(a, torque_limit=a.torque_limit * d.value)
        return replace(plan, actuators=tuple(servo(a) for a in plan.actuators))
    if d.kind == "friction":
        def slippery(g: Geom) -> Geom:
            return replace(g, friction=d.value,
                           friction_along=None if g.friction_along is None else d.value)
        return replace(plan, links=tuple(replace(lk, geoms=tuple(slippery(g) for g in lk.geoms))
                                         for lk in plan.links))
    return _reshaped(plan, d)


def _reshaped(plan: BodyPlan, d: Damage) -> BodyPlan:
    """A lower leg shortened (``value`` of its length) or cut off at its joint."""
    def link(lk: Link) -> Link:
        if lk.name != d.target:
            return lk
        if d.kind == "missing":
            return replace(lk, mass=STUMP_MASS, inertia=None,
                           geoms=(Geom("sphere", (STUMP_RADIUS,), rgba=lk.geoms[-1].rgba,
                                       friction=lk.geoms[-1].friction,
                                       name=lk.geoms[-1].name),))
        f = d.value
        return replace(lk, mass=lk.mass * f, inertia=None, geoms=tuple(
            replace(g, pos=(g.pos[0] * f, g.pos[1] * f, g.pos[2] * f),
                    size=(g.size[0], g.size[1] * f) if _along_z(g) else g.size)
            for g in lk.geoms))

    def sensor(s: Sensor) -> Sensor:
        if s.target != d.target or s.kind in JOINT_SENSORS:
            return s
        if d.kind == "missing":
            return replace(s, pos=(0.0, 0.0, 0.0), size=STUMP_RADIUS + 0.004)
        f = d.value
        return replace(s, pos=(s.pos[0] * f, s.pos[1] * f, s.pos[2] * f))

    return replace(plan, links=tuple(link(lk) for lk in plan.links),
                   sensors=tuple(sensor(s) for s in plan.sensors))


def _along_z(g: Geom) -> bool:
    """A capsule or cylinder whose axis is the link's z axis (its length is the leg's)."""
    return g.kind in ("capsule", "cylinder") and g.quat == (1.0, 0.0, 0.0, 0.0)
