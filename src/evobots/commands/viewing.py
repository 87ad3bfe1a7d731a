"""Seeing a run's champion: ``evobots replay`` (a video file) and ``evobots view`` (a window).

Both re-simulate the champion with the environment's ``replay(champion, seconds, fps)``, which
physics environments provide. Both check what they can (the run, the output file, the display)
before simulating. Exit status: 0 done; 2 bad input, an environment that cannot replay, or ``view``
without a display GLFW can open (nothing was shown, so it is not a success); 1 when
``replay`` found no OpenGL to render with (its one line says what to install).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from ..errors import UserError
from .argtypes import seconds, whole


def register(sub: Any) -> None:
    p = sub.add_parser("replay", help="re-simulate a run's champion and write a video")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--video", type=Path, metavar="FILE",
                   help="video file, .mp4 or .gif (default RUN_DIR/replay.mp4)")
    p.add_argument("--seconds", type=seconds(3600), metavar="S",
                   help="simulated seconds (default: the environment's evaluation time)")
    p.add_argument("--width", type=whole(16, 4096), default=640)
    p.add_argument("--height", type=whole(16, 4096), default=480)
    pick = p.add_mutually_exclusive_group()
    pick.add_argument("--elite", type=whole(0, 10**9), metavar="N",
                      help="a map's N-th best elite instead of the champion (0: the best)")
    pick.add_argument("--cell", type=whole(0, 10**9), metavar="C",
                      help="the elite in cell C of a map (archive.npz)")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("view", help="play a run's champion in MuJoCo's viewer (needs a display)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--seconds", type=seconds(3600), metavar="S",
                   help="simulated seconds (default: the environment's evaluation time)")
    p.set_defaults(func=cmd_view)


def open_replayable(run_dir: Path) -> Any:
    """The :class:`~evobots.runs.RunLoop` of a run whose champion can be replayed; checks
    only files and the environment, so it is quick and fails before any simulation."""
    from ..runs import RunLoop

    runner = RunLoop.open(run_dir)
    if not callable(getattr(runner.environment, "replay", None)):
        runner.environment.close()
        raise UserError(f"{run_dir}: environment {runner.config.environment.kind} is not a physics "
                        "simulation; "
                        "it has nothing to replay")
    if runner.optimizer.best_genome is None:
        runner.environment.close()
        raise UserError(f"{run_dir}: the run has no champion yet (no generation finished)")
    return runner


def load_replay(run_dir: Path, seconds: float | None, runner: Any = None, *,
                elite: int | None = None, cell: int | None = None) -> Any:
    """The champion's :class:`~evobots.sim.replay.Replay` for a finished (or running) run,
    or that of one elite of its map (``elite``: the N-th best; ``cell``: the one there)."""
    runner = runner or open_replayable(run_dir)
    try:
        if elite is None and cell is None:
            who = runner.champion()
        else:
            from ..runs.elites import elite_champion

            who = elite_champion(runner.store, runner.config.seed, runner.optimizer.space,
                                 elite=elite, cell=cell)
        return runner.environment.replay(who, seconds=seconds)
    finally:
        runner.environment.close()


def cmd_replay(args: argparse.Namespace) -> int:
    from ..report.video import render_video, writable_video

    # A bad name or folder fails before the simulation runs.
    video = args.video or (args.run_dir / "replay.mp4")
    try:
        out = writable_video(video, "--video")
    except UserError as e:
        raise UserError(str(e) if str(e).startswith("--video") else f"--video {e}") from None
    replay = load_replay(args.run_dir, args.seconds, elite=args.elite, cell=args.cell)
    written = render_video(replay, out, width=args.width, height=args.height)
    if written is None:
        return 1
    print(written)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from .._gl import has_display

    runner = open_replayable(args.run_dir)  # a bad run dir says so, display or not
    try:
        if not has_display(os.environ):
            raise UserError(f"no display: `evobots view` opens a window; write a video "
                            f"instead with `evobots replay {args.run_dir}`")
        _check_window(args.run_dir)
    except UserError:
        runner.environment.close()
        raise
    play(load_replay(args.run_dir, args.seconds, runner))
    return 0


def _check_window(run_dir: Path) -> None:
    """Refuse in one line when GLFW cannot start on this display: MuJoCo's viewer would
    otherwise print GLFW's warnings and end the process from C, with no message of ours."""
    import warnings

    try:
        import glfw
    except Exception as e:  # ImportError, or glfw's own OSError without its library
        raise UserError(f"cannot open MuJoCo's viewer: GLFW is unavailable ({e})"
                        .splitlines()[0]) from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # glfw reports "Failed to open display" as warnings
        ok = glfw.init()
    if not ok:
        where = os.environ.get("WAYLAND_DISPLAY") or os.environ.get("DISPLAY") or "?"
        raise UserError(f"cannot open a window on display {where}; write a video instead "
                        f"with `evobots replay {run_dir}`")


def play(replay: Any) -> None:
    """Loop the replay in MuJoCo's passive viewer, in real time, until the window closes.

    It is drawn as videos are (:class:`~evobots.report.video.Drawing`: the replay's plan
    and terrain, every link posed from the recorded data), whichever engine recorded it;
    the camera follows the tracked body and can still be turned and panned.
    """
    import mujoco
    import mujoco.viewer

    from ..report.video import Drawing, make_camera

    drawing = Drawing(replay)
    data = drawing.pose(0)
    try:
        viewer = mujoco.viewer.launch_passive(drawing.model, data)
    except Exception as e:  # no GL on the display, or macOS without mjpython
        raise UserError(f"cannot open MuJoCo's viewer: {e}".splitlines()[0]) from None
    with viewer:
        tracked = drawing.tracked is not None
        if tracked:
            cam = make_camera(drawing)
            with viewer.lock():
                viewer.cam.type = cam.type
                viewer.cam.distance, viewer.cam.lookat[:] = cam.distance, cam.lookat
                viewer.cam.azimuth, viewer.cam.elevation = cam.azimuth, cam.elevation
            last = drawing.com()
        start = time.perf_counter()
        while viewer.is_running():
            frame = int((time.perf_counter() - start) * replay.fps) % replay.frames
            with viewer.lock():
                drawing.pose(frame)
                if tracked:
                    # Follow the robot by its own motion, keeping the user's panning.
                    com = drawing.com()
                    viewer.cam.lookat[:] += com - last
                    last = com
            viewer.sync()
            time.sleep(1.0 / replay.fps)
