"""Render a run's artifacts into files: the one place that turns parts' plain data into
pictures, videos and programs.

Environments, controller encodings and the run loop hand back :mod:`evobots.artifacts`
(a fitness history, a replay, paths on a field, a behaviour program, a CGP graph) and never
import this package; :func:`render` writes each into the run directory under the names
runs have always had (``fitness.png``, ``champion.png`` and ``champion.mp4``,
``path.png``/``path.gif``, ``archive.png``, ``best.lasm``, ``cgp.svg``/``cgp.png``,
``controller.c`` and ``controller.py``), and :func:`export` writes one in a format of
``evobots export``.
:mod:`evobots.api` installs :func:`render` as the renderer runs use
(:func:`evobots.artifacts.install_renderer`).

The renderers are imported when an artifact of theirs comes, so that ``import evobots``
loads neither matplotlib nor MuJoCo.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..artifacts import ArchiveMap, Artifact, FitnessHistory, Output, ReplayMedia


def render(items: Sequence[Output], run_dir: Path, *, quiet: bool = True,
           video: bool = True) -> list[Path]:
    """The files of ``items`` in ``run_dir``, in order: paths (files a part wrote itself)
    as they are, each artifact rendered (``quiet=False``: say what is slow; ``video``:
    film replays, else their stills only)."""
    out: list[Path] = []
    for item in items:
        if isinstance(item, Path):
            out.append(item)
        else:
            out += render_artifact(item, Path(run_dir), quiet=quiet, video=video)
    return out


def render_artifact(artifact: Artifact, run_dir: Path, *, quiet: bool = True,
                    video: bool = True) -> list[Path]:
    """The files one artifact becomes in ``run_dir``."""
    from ..controllers.cgp import CGPProgram
    from ..environments.light_field import FieldPaths, LasmProgram

    if isinstance(artifact, FitnessHistory):
        from .plots import plot_fitness

        return [plot_fitness(artifact.rows, artifact.individuals, run_dir / "fitness.png",
                             title=artifact.title)]
    from ..runs.adapt import AdaptTrials

    if isinstance(artifact, AdaptTrials):
        from .adapt_plot import plot_trials

        return [plot_trials(artifact.trials, run_dir / "adapt.png", damage=artifact.damage,
                            baseline=artifact.baseline, title=artifact.title)]
    from ..runs.robustness import RobustnessSamples

    if isinstance(artifact, RobustnessSamples):
        from .robustness_plot import plot_robustness

        return [plot_robustness(artifact.engines, run_dir / "robustness.png", artifact.gap,
                                title=artifact.title)]
    if isinstance(artifact, ArchiveMap):
        import numpy as np

        from .archive_map import plot_archive

        with np.load(artifact.archive, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        return [plot_archive(arrays, run_dir / "archive.png", title=artifact.title)]
    if isinstance(artifact, ReplayMedia):
        from ..sim.replay import Replay
        from .video import champion_media

        return champion_media(Replay.load(artifact.replay), run_dir,
                              basename=artifact.basename, quiet=quiet,
                              video=video and artifact.video)
    if isinstance(artifact, FieldPaths):
        from .paths import plot_paths, write_path_gif

        if artifact.animated:
            return [write_path_gif(artifact.arena, artifact.panels, artifact.xy,
                                   run_dir / "path.gif")]
        return [plot_paths(artifact.arena, artifact.panels, artifact.xy, artifact.fitness,
                           run_dir / "path.png", title=artifact.title)]
    if isinstance(artifact, LasmProgram):
        return [export(artifact, "lasm", run_dir / "best.lasm")]
    if isinstance(artifact, CGPProgram):
        from .cgp_diagram import draw_graph

        out = draw_graph(artifact.graph, run_dir / "cgp.svg")
        for fmt, name in (("c", "controller.c"), ("python", "controller.py")):
            out.append(export(artifact, fmt, run_dir / name))
        return out
    raise TypeError(f"no renderer for {type(artifact).__name__}")


def export(artifact: Artifact, fmt: str, out: Path) -> Path:
    """Write ``artifact`` in ``fmt`` (one of its ``formats``: a program's language) to
    ``out``; returns ``out``."""
    from ..controllers.cgp import CGPProgram
    from ..environments.light_field import LasmProgram

    if fmt not in artifact.formats:
        raise NotImplementedError(fmt)
    if isinstance(artifact, LasmProgram):
        from .lasm import write_lasm

        return write_lasm(artifact.blocks, artifact.genes, out, note=artifact.note)
    if isinstance(artifact, CGPProgram):
        from .cgp_export import code

        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(code(artifact, fmt))
        return out
    raise NotImplementedError(fmt)
