"""Artifacts: what a part hands back for :mod:`evobots.report` to render, as plain data.

No part below ``report/`` draws a picture or writes a program: an environment returns its
champion's replay to film, its paths on the field or its behaviour program; a controller
encoding returns its graph; the run loop returns the fitness history. The layer above
renders each one into the run directory (or, for ``evobots export``, into the file named):
:func:`render` hands them to the renderer that layer installed (:mod:`evobots.api`
installs :func:`evobots.report.render.render` on import), so dependencies keep pointing
down while every run writes the same files wherever it runs (a sweep's worker, a Ray task).

The artifact classes of one part live with that part (``controllers/cgp.py``'s graph,
``environments/light_field.py``'s paths and program); the ones any part may return live here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np


@dataclass(frozen=True)
class Artifact:
    """Something of a run to render: a subclass holds the data, report/ draws it."""

    #: The ``evobots export --format`` names it is rendered to (a program's languages).
    formats: ClassVar[tuple[str, ...]] = ()


@dataclass(frozen=True)
class FitnessHistory(Artifact):
    """A run's history rows and every individual's fitness: ``fitness.png``."""

    rows: list[dict[str, Any]]
    individuals: list[np.ndarray]
    title: str = ""


@dataclass(frozen=True)
class ReplayMedia(Artifact):
    """A replay saved in the run directory (``replay.npz``), to film: ``{basename}.png``
    (a still) and, unless the run says no video, ``{basename}.mp4``."""

    replay: Path
    basename: str = "champion"
    #: False: its still only, even where the run films its replays.
    video: bool = True


@dataclass(frozen=True)
class ArchiveMap(Artifact):
    """A map of elites saved in the run directory (``archive.npz``: the elites' fitness
    and measures, the measure names and ranges, the cells), to draw: ``archive.png``."""

    archive: Path
    title: str = ""


#: What a run hands over: files a part wrote itself (data: robot.json, replay.npz) pass
#: through as they are, in order with the artifacts to render.
Output = Path | Artifact


class Renderer(Protocol):
    def __call__(self, items: Sequence[Output], run_dir: Path, *, quiet: bool = True,
                 video: bool = True) -> list[Path]: ...


_renderer: Renderer | None = None


def install_renderer(renderer: Renderer) -> None:
    """Make ``renderer`` the one :func:`render` uses (the layer above report/ calls this)."""
    global _renderer
    _renderer = renderer


def render(items: Sequence[Output], run_dir: Path, *, quiet: bool = True,
           video: bool = True) -> list[Path]:
    """The files of ``items`` in ``run_dir``, in order: paths as they are, each artifact
    rendered by the installed renderer (``quiet=False``: it says what is slow; ``video``:
    films replays, else stills only)."""
    if _renderer is None:
        if any(isinstance(item, Artifact) for item in items):
            raise RuntimeError("no renderer installed: import evobots (its api installs "
                               "evobots.report's)")
        return [item for item in items if isinstance(item, Path)]
    return _renderer(items, run_dir, quiet=quiet, video=video)

