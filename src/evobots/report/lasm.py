"""LEGO Scout assembler (LASM) for a behaviour string, in seed 000's generated format.

Every block becomes one call of a Scout ROM subroutine: its two arguments go in the local
variables 10 and 11 (``Arg1``, ``Arg2``; source 2 means "constant"), then ``calls``::

      // Turn right (B03)
      setv Arg1,2,3
      setv Arg2,2,200
      calls 4

Mapping of blocks to ROM calls (``Arg2`` is the block's duration in 10 ms ticks):

============================  =====  ====  ==============================================
block                         calls  Arg1  where the numbers come from
============================  =====  ====  ==============================================
straight line / drive         4      1     Scout motion-rule numbering (1 = forward)
zig zag (scout-rom B02)       4      2     Scout motion-rule numbering (2 = zigzag)
turn right                    4      3     the seed's example program
turn left                     4      4     the seed's example program
circle (light-ga B02)         4      5     assumed (motion rule 5 = loop A)
scout-rom B05-B09             4      5-9   assumed: the modelling page's order
bug dance (light-ga B07)      4      7     assumed (motion rule 7 = loop A-B)
seek / search light spot      9      1     the seed's example program
search dark spot              9      2     Scout light-rule numbering (2 = seek dark)
stop when bright enough       9      5     Scout light-rule numbering (5 = off when)
============================  =====  ====  ==============================================

The seed's example shows only ``calls 4`` with Arg1 3 and 4 (its comments call B03 "turn
left", but its block list says B03 is "turn right"; we follow the list and keep Arg1 3 for
right, 4 for left) and ``calls 9`` with Arg1 1. The rest follow the numbering of the Scout's
motion and light rules and should be checked against the Scout SDK before a download.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..controllers.blocks import BlockSet, format_sequence


def lasm_program(blocks: BlockSet, genes: Sequence[int], note: str = "") -> str:
    """The LASM source for a flat block sequence (0-based indices into ``blocks``)."""
    string = format_sequence([g + 1 for g in genes])
    lines = [
        "// Automatically generated program for the Lego Scout pBrick",
        f"// by a Genetic Algorithm search: {string}",
    ]
    if note:
        lines.append(f"// {note}")
    lines += [
        "",
        '#include "ScoutDef.h"',
        "",
        "#define Arg1 10",
        "#define Arg2 11",
        "",
        "",
        "task 0",
        "",
        "  // Play system sound at start of program",
        "  plays 3",
        "",
    ]
    for g in genes:
        b = blocks.blocks[g]
        lines += [
            f"  // {b.name} ({b.code})",
            f"  setv Arg1,2,{b.scout.arg1}",
            f"  setv Arg2,2,{b.ticks}",
            f"  calls {b.scout.sub}",
            "",
        ]
    lines.append("endt")
    return "\n".join(lines) + "\n"


def write_lasm(blocks: BlockSet, genes: Sequence[int], out: Path, note: str = "") -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(lasm_program(blocks, genes, note))
    return out
