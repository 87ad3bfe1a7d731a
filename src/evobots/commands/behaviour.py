"""``evobots behaviour STRING``: simulate a hand-written behaviour string and print its fitness.

The string uses seed 000's block grammar (``B1B2``, ``B1{B2}6``, ``{B1{B3B2}3}2``; ``B1`` and
``B01`` are the same block). It runs on the light-seeker's default field (640x480, robot in
the middle facing up) with the light at each ``--light`` position in turn (default: the
preset's three positions), exactly as the GA scores a string. A bad string is one line
naming the column, exit status 2.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..files import picture_file
from .argtypes import whole


def register(sub: Any) -> None:
    from ..controllers.blocks import BLOCK_SETS

    p = sub.add_parser("behaviour",
                       help="simulate a behaviour string such as '{B1{B3B2}3}2' and print "
                            "its fitness")
    p.add_argument("string", metavar="STRING",
                   help="blocks and repetitions, e.g. B05B01B01B02 or '{B1{B3B2}3}2'")
    p.add_argument("--blocks", choices=list(BLOCK_SETS), default="light-ga",
                   help="block set: light-ga (the breeding page's B01-B07, default), "
                        "scout-rom (the modelling page's B01-B10) or example (seek, drive "
                        "straight, stop when bright)")
    p.add_argument("--light", dest="lights", action="extend", nargs="+", default=[],
                   metavar="X,Y", help="light position(s) in pixels (default: the "
                                       "light-seeker preset's three)")
    # `--light -10,-10`: argparse before Python 3.12.7 reads only plain numbers ("-10") as
    # negative values and anything else after a dash as an option; this command has no
    # option that starts with a digit, so a dash and a digit always begin a value.
    p._negative_number_matcher = re.compile(r"^-\.?\d")
    p.add_argument("--png", type=Path, metavar="FILE",
                   help="draw the field and the robot's path, one panel per light")
    p.add_argument("--expand", action="store_true",
                   help="print the expanded block sequence the robot runs")
    p.add_argument("--seed", type=whole(0), default=0,
                   help="seed of the random blocks (scout-rom B08, B09)")
    p.set_defaults(func=cmd_behaviour)


def parse_light(text: str) -> tuple[float, float]:
    """``"X,Y"`` as a light position; a bad one is a :class:`UserError`."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = (float(p) for p in parts)
    except ValueError:
        raise UserError(f"--light {text}: expected X,Y in pixels, e.g. 470,120") from None
    if not (abs(x) < float("inf") and abs(y) < float("inf")):
        raise UserError(f"--light {text}: expected finite X,Y in pixels")
    return x, y


def cmd_behaviour(args: argparse.Namespace) -> int:
    import numpy as np

    from ..controllers.block_program import RANDOM_BLOCKS_STREAM
    from ..controllers.blocks import expand, format_behaviour, format_sequence, get_block_set
    from ..controllers.blocks import parse_behaviour as parse
    from ..environments.light_field import (
        DEFAULT_POSITIONS,
        FieldSection,
        LightSection,
        make_world,
        run_strings,
    )
    from ..problem import rng_for
    from ..sim.field2d import Arena

    blocks = get_block_set(args.blocks)
    tree = parse(args.string, blocks)
    if args.png is not None:
        picture_file(args.png, "--png")
    seq = expand(tree)
    lights = [parse_light(t) for t in args.lights] or list(DEFAULT_POSITIONS)
    world = make_world(FieldSection.model_validate({}), LightSection.model_validate({}))
    for text, (x, y) in zip(args.lights, lights, strict=False):
        if not (0 <= x < world.width and 0 <= y < world.height):
            raise UserError(f"--light {text}: outside the {world.width}x{world.height} field "
                            f"(0 <= X < {world.width}, 0 <= Y < {world.height})")

    noun = "block" if len(seq) == 1 else "blocks"
    print(f"behaviour: {format_behaviour(tree)}  ({blocks.name}, {len(seq)} {noun}, "
          f"{sum(blocks.block(n).seconds for n in seq):g} s)")
    if args.expand:
        print(f"expanded:  {format_sequence(seq)}")
        for i, n in enumerate(seq, 1):
            b = blocks.block(n)
            print(f"  {i:3d}  {b.code}  {b.name} ({b.seconds:g} s)")

    arena = Arena(world, tuple(lights))
    n = len(lights)
    genes = np.asarray(seq, dtype=np.int64) - 1
    rows = np.repeat(genes[None], n, axis=0)
    idx = np.arange(n)
    randoms = None
    if blocks.has_random:
        r = rng_for((args.seed, 0, 0), RANDOM_BLOCKS_STREAM).random(len(seq))
        randoms = np.repeat(r[None], n, axis=0)
    fit, rollout = run_strings(blocks, arena, rows, idx, randoms, record=args.png is not None)
    for (x, y), f in zip(lights, fit, strict=True):
        print(f"light at ({x:g}, {y:g}): fitness {f:g}")
    if n > 1:
        print(f"fitness: {fit.mean():g} (mean over {n} light positions)")
    else:
        print(f"fitness: {fit[0]:g}")
    if args.png is not None:
        from ..report.paths import plot_paths

        assert rollout.xy is not None
        try:
            out = plot_paths(arena, idx, rollout.xy, fit, args.png,
                             title=f"{format_behaviour(tree)}  ({blocks.name})")
        except (OSError, ValueError) as e:  # the disk filled up, the folder went away
            raise UserError(f"--png {args.png}: cannot write the picture ({e})") from None
        print(f"picture: {out}")
    return 0
