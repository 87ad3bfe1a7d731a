"""One CGP brain per creature, run once per joint: a closed-loop controller for any body.

Seed 002 (5.2.2) proposes evolving bodies and controllers together; Sims (1994) gave each
body part its own copy of a network reading that part's sensors. A creature's DNA may
decode to any number of joints, so its brain here is **one** CGP graph that every joint runs
on its own signals, as Sims's per-part networks did (:class:`JointBrains`). Joint ``j``'s
inputs, in :data:`BRAIN_INPUTS` order:

- its angle and speed, and those of its parent joint (the nearest hinge towards the root;
  0 for a joint on the root), scaled to [-1, 1];
- whether its link touches anything (0 or 1);
- the root's pitch and roll (the world-vertical components of its x and y axes);
- the joint's own wave motor from the DNA (seed 001's pulse or sine, times its gain): the
  body's own rhythm, different per joint, which a brain may pass on, shape or ignore. A
  brain is therefore never worse placed than the open-loop motors it replaces.

Its one output is the joint's servo target in [-1, 1]. Which sensor columns feed which
input is data (``wiring``, per creature and joint, from its body plan), so the controller
knows nothing of robots.
"""

from __future__ import annotations

import numpy as np

from .base import Controller

#: A joint brain's inputs, in order.
BRAIN_INPUTS = ("angle", "speed", "parent_angle", "parent_speed", "touch", "pitch", "roll",
                "wave")
#: The inputs read from sensors (all but the wave), the columns of a wiring row.
SENSED = len(BRAIN_INPUTS) - 1


class JointBrains(Controller):
    """``n`` creatures' brains, each run once per joint.

    ``brains``: a controller batch of ``n · J`` rows (row ``i · J + j``: creature i's graph,
    for its joint slot j) with :data:`BRAIN_INPUTS` inputs and one output; ``wiring``:
    ``(n, J, SENSED)`` sensor-vector columns of each joint's sensed inputs (-1: reads 0);
    ``waves``: the creatures' open-loop motors, ``(n, J)`` outputs; ``joints``: each
    creature's joint count (the slots beyond it give 0).
    """

    reads_sensors = True

    def __init__(self, brains: Controller, wiring: np.ndarray, waves: Controller,
                 joints: np.ndarray) -> None:
        self.brains, self.waves = brains, waves
        self.wiring = np.asarray(wiring, dtype=np.int64)
        self.joints = np.asarray(joints, dtype=np.int64)
        n, j, k = self.wiring.shape
        if k != SENSED or brains.n != n * j or waves.n != n or waves.n_outputs < j:
            raise ValueError("joint brains: the brains, wiring and waves do not match")
        self._live = np.arange(j)[None, :] < self.joints[:, None]
        self._rows = np.arange(n)[:, None, None]

    @property
    def n(self) -> int:
        return int(self.wiring.shape[0])

    @property
    def n_outputs(self) -> int:
        return int(self.wiring.shape[1])

    def reset(self) -> None:
        self.brains.reset()
        self.waves.reset()

    def inputs(self, t: float, sensors: np.ndarray) -> np.ndarray:
        """``(n, J, len(BRAIN_INPUTS))``: every joint's inputs now."""
        s = np.asarray(sensors, dtype=np.float64)
        padded = np.concatenate([s, np.zeros((len(s), 1))], axis=1)  # column -1 reads 0
        sensed = padded[self._rows, self.wiring]
        wave = self.waves(t, s)[:, : self.n_outputs, None]
        return np.concatenate([sensed, wave], axis=2)

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        n, j = self.n, self.n_outputs
        x = self.inputs(t, sensors).reshape(n * j, len(BRAIN_INPUTS))
        out = np.asarray(self.brains(t, x), dtype=np.float64).reshape(n, j)
        return np.where(self._live, out, 0.0)

    def take(self, rows: np.ndarray) -> JointBrains:
        rows = np.asarray(rows, dtype=np.int64)
        j = self.n_outputs
        slots = (rows[:, None] * j + np.arange(j)[None, :]).reshape(-1)
        return JointBrains(self.brains.take(slots), self.wiring[rows], self.waves.take(rows),
                           self.joints[rows])
