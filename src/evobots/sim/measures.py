"""Behaviour measures of a trajectory: where a gait went and how it moved, as numbers.

A quality-diversity optimizer maps individuals by these (Cully et al. 2015 used a hexapod's
six duty factors); they are pure functions of the :class:`~evobots.sim.backend.Trajectory`
the fitness came from, so no second simulation is needed. Every value is finite: a rollout
that diverged measures as the robot standing at its start, and its fitness says it failed.
"""

from __future__ import annotations

import math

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
