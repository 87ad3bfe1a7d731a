"""A recorded simulation as engine-neutral data: every link's world pose per frame.

A :class:`Replay` holds the :class:`~evobots.sim.plan.BodyPlan` and the
:class:`~evobots.sim.terrain.Terrain` it ran on and, for every frame (``fps`` a second), the
position and orientation of each of the plan's links in the world: what any engine can
record and what it takes to draw the run again. Physics environments make one with
``environment.replay(champion, seconds, fps)`` from :meth:`Backend.record
<evobots.sim.backend.Backend.record>`'s :class:`Poses`; :mod:`evobots.report.video` draws
it (stills, videos) and ``evobots view`` plays it back, whichever engine recorded it.

:meth:`Replay.save` writes it as one ``.npz`` (``replay.npz`` in a quadruped run directory):
the pose arrays, plus the plan, the terrain and ``meta`` as JSON strings; :meth:`Replay.load`
reads it back exactly. Nothing here imports an engine.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .plan import BodyPlan
from .terrain import Terrain

#: Version of the ``.npz`` layout written by :meth:`Replay.save`.
FORMAT = 1


class Poses(NamedTuple):
    """World poses of a plan's links, frame by frame, in plan order."""

    pos: np.ndarray  # (F, L, 3) link frame origins, m
    quat: np.ndarray  # (F, L, 4) link frame orientations, (w, x, y, z)


@dataclass
class Replay:
    """``pos[t, i]`` / ``quat[t, i]``: the world pose of ``plan.links[i]``'s frame at frame
    ``t`` (``fps`` frames a second); quaternions are ``(w, x, y, z)``."""

    plan: BodyPlan
    terrain: Terrain
    pos: np.ndarray  # (F, L, 3)
    quat: np.ndarray  # (F, L, 4)
    fps: int = 30
    #: Name of the link the camera follows (with the links below it: the robot, for its
    #: root), or None for a fixed camera.
    track_body: str | None = None
    #: Annotations (fitness, labels...); JSON data, as they are saved with the replay.
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, plan: BodyPlan, terrain: Terrain, poses: Poses, fps: int = 30,
           track_body: str | None = None, meta: dict[str, Any] | None = None) -> Replay:
        return cls(plan, terrain, poses.pos, poses.quat, fps, track_body, meta or {})

    @property
    def frames(self) -> int:
        return len(self.pos)

    @property
    def seconds(self) -> float:
        return self.frames / self.fps

    def check(self) -> None:
        """Raise ``ValueError`` naming what does not fit (shapes, fps, the tracked link)."""
        n = len(self.plan.links)
        pos, quat = np.asarray(self.pos), np.asarray(self.quat)
        if pos.ndim != 3 or pos.shape[1:] != (n, 3) or len(pos) == 0:
            raise ValueError(f"replay.pos has shape {pos.shape}; expected (frames > 0, "
                             f"{n} links, 3)")
        if quat.shape != (len(pos), n, 4):
            raise ValueError(f"replay.quat has shape {quat.shape}; expected "
                             f"({len(pos)}, {n} links, 4)")
        if self.fps <= 0:
            raise ValueError(f"replay.fps = {self.fps}: must be > 0")
        names = [lk.name for lk in self.plan.links]
        if self.track_body is not None and self.track_body not in names:
            raise ValueError(f"replay.track_body = {self.track_body!r}: no such link in "
                             f"body plan {self.plan.name}")

    # ------------------------------------------------------------------ files
    def save(self, path: Path) -> Path:
        """Write as ``.npz`` (aside, then renamed: never a half-written file); returns path."""
        self.check()
        path = Path(path)
        part = path.with_name(f".{path.name}.partial")
        try:
            with open(part, "wb") as f:
                np.savez_compressed(
                    f, format=np.array(FORMAT), fps=np.array(self.fps),
                    pos=np.asarray(self.pos, dtype=np.float64),
                    quat=np.asarray(self.quat, dtype=np.float64),
                    track_body=np.array(self.track_body or ""),
                    plan=np.array(self.plan.to_json(indent=None)),
                    terrain=np.array(self.terrain.to_json(indent=None)),
                    meta=np.array(json.dumps(self.meta, default=_plain)))
            os.replace(part, path)
        finally:
            part.unlink(missing_ok=True)
        return path

    @classmethod
    def load(cls, path: Path) -> Replay:
        """A replay written by :meth:`save`; ``ValueError`` names a file that is not one."""
        try:
            z = np.load(Path(path), allow_pickle=False)
        except (OSError, ValueError, EOFError) as e:  # not a zip, or a pickle
            raise ValueError(f"{path}: not a replay ({e})".splitlines()[0]) from None
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError(f"{path}: not a replay (a single array, not an .npz)")
        with z:
            try:
                version = int(z["format"])
                if version != FORMAT:
                    raise ValueError(f"{path}: replay format {version}, this evobots reads "
                                     f"{FORMAT}")
                track = str(z["track_body"])
                replay = cls(BodyPlan.from_json(str(z["plan"])),
                             Terrain.from_json(str(z["terrain"])), z["pos"], z["quat"],
                             int(z["fps"]), track or None, json.loads(str(z["meta"])))
            except (KeyError, OSError, EOFError, zipfile.BadZipFile) as e:
                raise ValueError(f"{path}: not a replay ({e})".splitlines()[0]) from None
        replay.check()
        return replay


def _plain(value: Any) -> Any:
    """numpy scalars and arrays in ``meta`` as JSON numbers and lists."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    raise TypeError(f"meta value {value!r} is not JSON data")
