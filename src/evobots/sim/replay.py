"""A recorded simulation, ready to render or view: the engine model plus its pose frames.

Physics tasks return one from ``task.replay(champion, seconds, fps)``; ``report.video`` turns
it into stills and videos and ``evobots view`` plays it back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Replay:
    """``qpos[t]`` is the engine's generalised position at frame ``t`` (``fps`` frames/s)."""

    model: Any  # mujoco.MjModel (kept untyped so this module imports without mujoco)
    qpos: np.ndarray
    fps: int = 30
    #: Name of the body the camera follows (the robot's torso), or None for a fixed camera.
    track_body: str | None = None
    #: Optional per-frame annotations (fitness so far, labels) for overlays.
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        return len(self.qpos) / self.fps
