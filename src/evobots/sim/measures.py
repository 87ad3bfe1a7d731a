"""Behaviour measures of a trajectory: where a gait went and how it moved, as numbers.

A quality-diversity optimizer maps individuals by these (Cully et al. 2015 used a hexapod's
six duty factors); they are pure functions of the :class:`~evobots.sim.backend.Trajectory`
the fitness came from, so no second simulation is needed. Every value is finite: a rollout
that diverged measures as the robot standing at its start, and its fitness says it failed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .backend import Trajectory


def _finite(traj: Trajectory) -> bool:
    return bool(np.isfinite(traj.root_pos).all())


def duty_factor(traj: Trajectory) -> np.ndarray:
    """The fraction of the samples in which each foot touches the ground, one per foot."""
    contact = np.asarray(traj.foot_contact, dtype=bool)
    if contact.ndim != 2 or not len(contact):
        return np.zeros(contact.shape[-1] if contact.ndim == 2 else 0)
    return contact.mean(axis=0).astype(np.float64)


def final_xy(traj: Trajectory) -> np.ndarray:
    """The root's horizontal displacement (m) from the first sample to the last."""
    if not _finite(traj) or len(traj.root_pos) < 2:
        return np.zeros(2)
    return np.asarray(traj.root_pos[-1, :2] - traj.root_pos[0, :2], dtype=np.float64)


def heading(traj: Trajectory) -> np.ndarray:
    """How far the robot turned (degrees, counter-clockwise positive) from the first sample
    to the last, from the root's unwrapped yaw; 0 where the backend records no yaw."""
    yaw = traj.yaw
    if yaw is None or len(yaw) < 2 or not np.isfinite(yaw).all():
        return np.zeros(1)
    return np.array([math.degrees(float(yaw[-1] - yaw[0]))])


def body_height(traj: Trajectory) -> np.ndarray:
    """The root's mean height (m) over the run: a crouch from an upright walk."""
    if not _finite(traj) or not len(traj.root_pos):
        return np.zeros(1)
    return np.array([float(np.mean(traj.root_pos[:, 2]))])


#: The gaits a quadruped's legs can be locked into (seed 002, 5.1.1: Miikkulainen grouped
#: legs "to act in unison, forming gaits like trot, canter and bound"): the leg pairs that
#: move in phase, the other pairs half a cycle apart.
GAIT_PAIRS = {
    "trot": ("diagonal",),     # FL with RR, FR with RL
    "pace": ("front_rear",),   # FL with RL, FR with RR: the legs of one side together
    "bound": ("left_right",),  # FL with FR, RL with RR: the front pair, then the rear
}
#: Which legs each pair relation pairs.
PAIRS = {
    "diagonal": (("FL", "RR"), ("FR", "RL")),
    "left_right": (("FL", "FR"), ("RL", "RR")),
    "front_rear": (("FL", "RL"), ("FR", "RR")),
}


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two series, 0 where either does not vary."""
    sa, sb = float(a.std()), float(b.std())
    if sa < 1e-9 or sb < 1e-9:
        return 0.0
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


def gait_symmetry(legs: dict[str, np.ndarray]) -> dict[str, Any]:
    """How symmetric a quadruped's gait is, from each leg's joint angles over the walk
    (``legs[name]``: a ``(T, joints)`` array, the same joints per leg, for FL, FR, RL, RR).

    Per pair relation (``diagonal``, ``left_right``, ``front_rear``) the mean correlation of
    the paired legs' angles, joint by joint, in [-1, 1]: +1 in phase, -1 half a cycle apart.
    Per gait of :data:`GAIT_PAIRS` a score in [0, 1]: the mean of its pairs' correlations and
    the other two relations' negated, 1 when its pairs move exactly in phase and the others
    exactly in antiphase, 0 for legs that move independently (or in another pattern).
    ``score`` is the best of them, ``gait`` its name; ``lame`` the legs that barely move
    (every joint's swing under a tenth of the liveliest leg's): a gait that drags a leg
    looks crippled.
    """
    relations: dict[str, float] = {}
    for rel, pairs in PAIRS.items():
        rs = [_corr(legs[a][:, j], legs[b][:, j]) for a, b in pairs
              for j in range(legs[a].shape[1])]
        relations[rel] = float(np.mean(rs)) if rs else 0.0
    gaits = {}
    for gait, together in GAIT_PAIRS.items():
        signed = [relations[r] if r in together else -relations[r] for r in PAIRS]
        gaits[gait] = float(np.clip(np.mean(signed), 0.0, 1.0))
    best = max(gaits, key=lambda g: gaits[g])
    swing = {leg: float(np.max(a.std(axis=0))) if a.size else 0.0 for leg, a in legs.items()}
    top = max(swing.values(), default=0.0)
    lame = [leg for leg, s in swing.items() if top > 0 and s < 0.1 * top]
    return {**{k: round(v, 4) for k, v in relations.items()},
            **{f"{g}_score": round(v, 4) for g, v in gaits.items()},
            "score": round(gaits[best], 4), "gait": best, "lame": lame}
