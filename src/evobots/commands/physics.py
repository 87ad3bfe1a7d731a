"""Physics commands: ``evobots export-model RUN_DIR --format mjcf [--out FILE]``.

Writes the champion's robot and terrain (the layout it was evaluated on) as a model file
that the engine loads on its own, e.g. ``mujoco.MjModel.from_xml_path(FILE)``; the MJCF
carries a ``settled`` keyframe with the exact evaluation start.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import UserError

SUFFIX = {"mjcf": ".xml"}


def register(sub: Any) -> None:
    p = sub.add_parser("export-model",
                       help="write a run's robot and terrain as an engine model file (MJCF)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--format", dest="fmt", default="mjcf", choices=sorted(SUFFIX),
                   help="model format (default mjcf)")
    p.add_argument("--out", type=Path, metavar="FILE",
                   help="output file (default RUN_DIR/champion.xml)")
    p.set_defaults(func=cmd_export_model)


def cmd_export_model(args: argparse.Namespace) -> int:
    from ..runs import Runner

    runner = Runner.open(args.run_dir)
    task = runner.task
    model_text = getattr(task, "model_text", None)
    if model_text is None:
        raise UserError(f"{args.run_dir}: task {runner.config.task} has no physics model "
                        "to export")
    if runner.ga.best_genome is None:
        raise UserError(f"{args.run_dir}: the run has no champion yet")
    from ..files import writable_file

    out = args.out or args.run_dir / f"champion{SUFFIX[args.fmt]}"
    try:
        writable_file(out, "--out")
        text = model_text(runner.champion(), args.fmt)
        out.write_text(text)
    except OSError as e:
        raise UserError(f"--out {out}: cannot write ({e.strerror})") from None
    finally:
        task.close()
    print(out)
    return 0
