"""Physics commands: ``evobots export-model RUN_DIR --format mjcf|urdf [--out FILE]``.

Writes the champion's robot and terrain (the layout it was evaluated on) as a model file
that the engine loads on its own, e.g. ``mujoco.MjModel.from_xml_path(FILE)``; the MJCF
carries a ``settled`` keyframe with the exact evaluation start. URDF holds the robot only
(``pybullet.loadURDF(FILE)``), as URDF has no terrain.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import UserError

SUFFIX = {"mjcf": ".xml", "urdf": ".urdf"}


def register(sub: Any) -> None:
    p = sub.add_parser("export-model",
                       help="write a run's robot (and terrain) as an engine model file "
                       "(MJCF, URDF)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--format", dest="fmt", default="mjcf", choices=sorted(SUFFIX),
                   help="model format (default mjcf)")
    p.add_argument("--out", type=Path, metavar="FILE",
                   help="output file (default RUN_DIR/champion.xml)")
    p.set_defaults(func=cmd_export_model)


def cmd_export_model(args: argparse.Namespace) -> int:
    from ..api import export_champion
    from ..runs import RunLoop

    runner = RunLoop.open(args.run_dir)
    formats = [f for f in runner.environment.export_formats if f in SUFFIX]
    if args.fmt not in formats:
        runner.environment.close()
        what = f"writes {', '.join(formats)}" if formats else "has no physics model to export"
        raise UserError(f"--format {args.fmt}: environment {runner.config.environment.kind} {what}")
    print(export_champion(runner, args.fmt, args.out, f"champion{SUFFIX[args.fmt]}"))
    return 0
