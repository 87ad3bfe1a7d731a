"""Behaviour blocks (seed 000): block sets, the repetition grammar, its parser and formatter.

A behaviour is a string of time-limited motor programs ("movement building blocks"), e.g.
``B1B2``, ``B1{B2}6`` or ``{B1{B3B2}3}2``. The grammar, with whitespace allowed
between items and before a repeat count (a block itself is written without spaces)::

    behaviour := item+
    item      := block | '{' item+ '}' count
    block     := ('B' | 'b') digits        # B1 and B01 name the same block; 1 .. MAX_BLOCK
    count     := digits                    # 1 .. MAX_REPEAT

``format_behaviour(parse_behaviour(s))`` is the canonical spelling (two-digit block numbers,
no spaces) and parses back to the same tree. Every error is a :class:`BehaviourError`: one
line that names a column, e.g. ``unexpected '}' at column 7``.

Each block carries its motion as data (:class:`Motion`, in the simulator's units: pixels,
seconds, radians) and the LEGO Scout ROM call that runs it on a real Scout (see
``docs/light-seeker.md`` for the mapping and where each number comes from). The vectorised
executor is :mod:`evobots.controllers.block_program`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ..errors import UserError

#: A ``{...}n`` repeat count must be in 1..MAX_REPEAT.
MAX_REPEAT = 999
#: Block numbers are at most this (two digits, as in the seed's ``B01``..``B10``); a block
#: set may be smaller.
MAX_BLOCK = 99
#: Repetitions may nest this deep.
MAX_DEPTH = 32
#: A behaviour may expand to at most this many blocks (keeps hand-written runs finite).
MAX_EXPANDED = 1000

#: Straight-line speed of the robot, pixels per second (1 pixel per simulation step).
SPEED = 40.0

MotionKind = Literal["open", "seek", "stop_if_bright", "random_turn"]


# ---------------------------------------------------------------------------- blocks
@dataclass(frozen=True)
class Segment:
    """A piece of an open-loop motion: ``seconds`` at forward speed ``v`` and turn rate ``w``.

    ``w > 0`` turns left (counter-clockwise on screen). A random zig zag scales ``w`` by a
    per-block random factor.
    """

    seconds: float
    v: float
    w: float


@dataclass(frozen=True)
class Motion:
    """What a block does.

    - ``open``: the segments, in order (a block shorter than its ticks idles at the end).
    - ``seek``: spin once round on the spot (``scan`` s) reading the light sensor, turn to the
      brightest (``target = "bright"``) or darkest direction seen (at most ``align`` s), then
      drive straight at ``v`` for the rest of the block (``v = 0``: stay facing it).
    - ``stop_if_bright``: if the light sensor reads at least the "bright enough" level, the
      robot stops for good (every later block is skipped); either way it stands still.
    - ``random_turn``: turn on the spot to a uniformly random new heading (``align`` s),
      then drive straight at ``v``.
    - ``random`` on an ``open`` motion scales every segment's turn rate by a random factor in
      [0.25, 1.75] drawn per block (random zig zag).
    """

    kind: MotionKind
    segments: tuple[Segment, ...] = ()
    target: Literal["bright", "dark"] = "bright"
    scan: float = 0.8
    align: float = 0.4
    v: float = SPEED
    random: bool = False


@dataclass(frozen=True)
class ScoutCall:
    """The Scout ROM subroutine call that runs a block: ``setv Arg1,2,arg1`` /
    ``setv Arg2,2,ticks`` / ``calls sub``. ``source`` says where the numbers come from."""

    sub: int
    arg1: int
    source: str


@dataclass(frozen=True)
class Block:
    """One behaviour block: its number in its set, the seed's name, what it does in the
    simulator and the Scout ROM call that does it on a real Scout."""

    number: int
    name: str
    motion: Motion
    scout: ScoutCall
    #: Duration in Scout timer ticks of 10 ms (the ``Arg2`` of the ROM call; 200 = 2 s).
    ticks: int = 200

    @property
    def code(self) -> str:
        return f"B{self.number:02d}"

    @property
    def seconds(self) -> float:
        return self.ticks / 100.0


@dataclass(frozen=True)
class BlockSet:
    """A numbered set of blocks; block ``Bk`` is ``blocks[k - 1]``."""

    name: str
    description: str
    blocks: tuple[Block, ...]

    def __len__(self) -> int:
        return len(self.blocks)

    def block(self, number: int) -> Block:
        return self.blocks[number - 1]

    def number_of(self, name: str) -> int:
        """The block number of the block called ``name`` (case-insensitive)."""
        for b in self.blocks:
            if b.name.lower() == name.lower():
                return b.number
        raise KeyError(name)

    @property
    def has_random(self) -> bool:
        return any(b.motion.kind == "random_turn" or b.motion.random for b in self.blocks)

    def span(self) -> str:
        return f"B01-B{len(self.blocks):02d}"


def _open(*segments: tuple[float, float, float]) -> Motion:
    return Motion("open", tuple(Segment(*s) for s in segments))


def _zigzag(legs: int, v: float, w: float) -> tuple[tuple[float, float, float], ...]:
    """``legs`` alternating turns over 2 s; the first and last are half as long, so the
    heading swings symmetrically about the starting heading and ends on it."""
    t = 2.0 / legs
    segs = [(t / 2, v, w)]
    segs += [(t, v, -w if i % 2 == 0 else w) for i in range(legs - 1)]
    segs.append((t / 2, v, -w if legs % 2 == 1 else w))
    return tuple(segs)


def _search(target: Literal["bright", "dark"]) -> Motion:
    """A 2 s search: one slow full turn on the spot (1.4 s) reading the sensor, then turn
    to the best heading seen (0.6 s). It does not drive: as on the modelling page (``B1B2``:
    seek, then drive straight) heading for the light is the next block's job. Looking costs
    a whole block of standing still, which is why a fixed light breeds open-loop strings."""
    return Motion("seek", target=target, scan=1.4, align=0.6, v=0.0)


_SEED = "seed 000's example program"
_RULES = "Scout rule numbering (assumed)"
_GUESS = "assumed"

Q = math.pi / 2  # a quarter turn

# The breeding page's blocks (the GA's alphabet).
LIGHT_GA = BlockSet(
    "light-ga",
    "seed 000's breeding blocks: straight line, circle, turns, search light/dark, bug dance",
    (
        Block(1, "Straight line", _open((2.0, SPEED, 0.0)), ScoutCall(4, 1, _RULES)),
        Block(2, "Circle", _open((2.0, SPEED, math.pi)), ScoutCall(4, 5, _GUESS)),
        Block(3, "Turn right", _open((2.0, SPEED, -Q / 2.0)), ScoutCall(4, 3, _SEED)),
        Block(4, "Turn left", _open((2.0, SPEED, Q / 2.0)), ScoutCall(4, 4, _SEED)),
        Block(5, "Search light spot", _search("bright"), ScoutCall(9, 1, _SEED)),
        Block(6, "Search dark spot", _search("dark"), ScoutCall(9, 2, _RULES)),
        Block(
            7,
            "Bug dance",
            _open(*_zigzag(8, SPEED, 3.0)),
            ScoutCall(4, 7, _GUESS),
        ),
    ),
)


# The modelling page's blocks: the Scout's own ROM motions.
SCOUT_ROM = BlockSet(
    "scout-rom",
    "seed 000's modelling blocks: the Scout ROM motions B01-B10",
    (
        Block(1, "Straight line", _open((2.0, SPEED, 0.0)), ScoutCall(4, 1, _RULES)),
        Block(2, "Zig zag", _open(*_zigzag(4, SPEED, 1.6)), ScoutCall(4, 2, _RULES)),
        Block(3, "Turn right", _open((2.0, SPEED, -Q / 2.0)), ScoutCall(4, 3, _SEED)),
        Block(4, "Turn left", _open((2.0, SPEED, Q / 2.0)), ScoutCall(4, 4, _SEED)),
        Block(
            5,
            "Turn right and back",
            _open((1.0, SPEED / 2, -Q), (1.0, -SPEED / 2, Q)),
            ScoutCall(4, 5, _GUESS),
        ),
        Block(
            6,
            "Turn left back and forth",
            _open((0.5, SPEED / 2, Q), (0.5, -SPEED / 2, -Q), (0.5, SPEED / 2, Q),
                  (0.5, -SPEED / 2, -Q)),
            ScoutCall(4, 6, _GUESS),
        ),
        Block(
            7,
            "Drive and turn back and forth",
            _open(*_zigzag(8, SPEED, 3.0)),
            ScoutCall(4, 7, _GUESS),
        ),
        Block(8, "Random turns", Motion("random_turn", align=0.4), ScoutCall(4, 8, _GUESS)),
        Block(
            9,
            "Random zig zag",
            Motion("open", tuple(Segment(*s) for s in _zigzag(4, SPEED, 1.6)), random=True),
            ScoutCall(4, 9, _GUESS),
        ),
        Block(10, "Seek bright light", _search("bright"), ScoutCall(9, 1, _SEED)),
    ),
)

# The modelling page's worked example: B1 seek, B2 drive straight, B3 stop when bright.
EXAMPLE = BlockSet(
    "example",
    "seed 000's worked example: B1 seek the light, B2 drive straight, B3 stop when bright",
    (
        Block(1, "Seek", Motion("seek", target="bright", v=0.0), ScoutCall(9, 1, _SEED),
              ticks=120),
        Block(2, "Drive straight", _open((2.0, SPEED, 0.0)), ScoutCall(4, 1, _RULES)),
        Block(3, "Stop when bright enough", Motion("stop_if_bright"), ScoutCall(9, 5, _RULES),
              ticks=10),
    ),
)

BLOCK_SETS: dict[str, BlockSet] = {s.name: s for s in (LIGHT_GA, SCOUT_ROM, EXAMPLE)}
BlockSetName = Literal["light-ga", "scout-rom", "example"]


def get_block_set(name: str) -> BlockSet:
    try:
        return BLOCK_SETS[name]
    except KeyError:
        raise UserError(f"unknown block set {name!r}: choose one of "
                        f"{', '.join(BLOCK_SETS)}") from None


# ---------------------------------------------------------------------------- grammar
class BehaviourError(UserError):
    """A behaviour string that does not parse: one line naming the column."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message)
        self.column = column


@dataclass(frozen=True)
class Ref:
    """One block, by number (1-based, as written)."""

    number: int


@dataclass(frozen=True)
class Repeat:
    """``{body}count``."""

    body: tuple[Node, ...]
    count: int


Node = Ref | Repeat
Behaviour = tuple[Node, ...]


def _show(ch: str) -> str:
    """A character quoted for an error message; repr keeps control characters on one line."""
    return repr(ch)


#: Longer behaviours are cut to this many characters (and "...") when an error quotes them.
QUOTE_MAX = 40


def _quote(text: str) -> str:
    """``text`` for an error message: one line (newlines are spaces) and at most QUOTE_MAX long."""
    flat = " ".join(text.split())
    return flat if len(flat) <= QUOTE_MAX else flat[:QUOTE_MAX - 3] + "..."


class _Parser:
    def __init__(self, text: str, blocks: BlockSet | None) -> None:
        self.text = text
        self.pos = 0
        self.blocks = blocks
        self.depth = 0
        #: Where each top-level item starts, for the "too many blocks" error.
        self.starts: list[int] = []

    def error(self, message: str, pos: int | None = None) -> BehaviourError:
        col = (self.pos if pos is None else pos) + 1
        return BehaviourError(f"{message} at column {col}", col)

    def skip_space(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos].isspace():
            self.pos += 1

    def peek(self) -> str | None:
        self.skip_space()
        return self.text[self.pos] if self.pos < len(self.text) else None

    def digits(self) -> tuple[str, int]:
        start = self.pos
        while self.pos < len(self.text) and self.text[self.pos] in "0123456789":
            self.pos += 1
        return self.text[start:self.pos], start

    def sequence(self, opener: int | None) -> tuple[Node, ...]:
        items: list[Node] = []
        while True:
            ch = self.peek()
            if ch is None:
                if opener is not None:
                    raise self.error(f"unclosed '{{' at column {opener + 1}: expected '}}'")
                return tuple(items)
            if ch == "}":
                if opener is None:
                    raise self.error("unexpected '}'")
                return tuple(items)
            if opener is None:
                self.starts.append(self.pos)
            items.append(self.item())

    def item(self) -> Node:
        ch = self.peek()
        assert ch is not None
        start = self.pos
        if ch in "Bb":
            self.pos += 1
            num, at = self.digits()
            if not num:
                raise self.error("expected a block number after 'B'", at)
            # Long digit strings are cut before int(): no huge ints, and Python's limit on
            # int() of over 4300 digits never comes into play.
            number = int(num) if len(num) <= 9 else 10**9
            if number < 1:
                raise self.error("block numbers start at B1", start)
            shown = f"B{number:02d}" if len(num) <= 9 else "B" + num[:9] + "..."
            if self.blocks is not None and number > len(self.blocks):
                raise self.error(f"no block {shown} in {self.blocks.name} "
                                 f"({self.blocks.span()})", start)
            if number > MAX_BLOCK:
                raise self.error(f"no block {shown}: block numbers go up to B{MAX_BLOCK}",
                                 start)
            return Ref(number)
        if ch == "{":
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise self.error(f"repetitions nested deeper than {MAX_DEPTH}", start)
            self.pos += 1
            body = self.sequence(start)
            self.depth -= 1
            if not body:
                raise self.error("empty repetition '{}'", start)
            self.pos += 1  # the '}'
            self.skip_space()
            num, at = self.digits()
            if not num:
                raise self.error("expected a repeat count after '}'", at)
            count = int(num) if len(num) <= 6 else MAX_REPEAT + 1
            if not 1 <= count <= MAX_REPEAT:
                shown = num if len(num) <= 9 else num[:9] + "..."
                raise self.error(f"repeat count {shown} must be in 1..{MAX_REPEAT}", at)
            return Repeat(body, count)
        raise self.error(f"unexpected {_show(ch)}")


def parse_behaviour(text: str, blocks: BlockSet | None = None) -> Behaviour:
    """Parse a behaviour string; with ``blocks`` given, every block must exist in that set.

    Raises :class:`BehaviourError` (one line, with a column) on any bad input, including a
    behaviour that would expand to more than :data:`MAX_EXPANDED` blocks.
    """
    p = _Parser(text, blocks)
    tree = p.sequence(None)
    if not tree:
        raise BehaviourError("empty behaviour: expected a block such as B01 at column 1", 1)
    n = expanded_length(tree)
    if n > MAX_EXPANDED:
        # Point at the top-level item that passes the limit.
        total, col = 0, 1
        for node, start in zip(tree, p.starts, strict=True):
            total += expanded_length((node,))
            if total > MAX_EXPANDED:
                col = start + 1
                break
        # Nested counts multiply (999 ** 32 is 96 digits): say "over a million" instead.
        size = f"{n}" if n <= 10**6 else "over a million"
        raise BehaviourError(f"{_quote(text)} expands to {size} blocks; at most {MAX_EXPANDED} "
                             f"are allowed (column {col})", col)
    return tree


def format_behaviour(tree: Behaviour) -> str:
    """The canonical spelling: ``B01{B03B02}3``."""
    out: list[str] = []
    for node in tree:
        if isinstance(node, Ref):
            out.append(f"B{node.number:02d}")
        else:
            out.append("{" + format_behaviour(node.body) + "}" + str(node.count))
    return "".join(out)


def expanded_length(tree: Behaviour) -> int:
    """Number of blocks ``tree`` expands to, computed without expanding it."""
    total = 0
    for node in tree:
        total += 1 if isinstance(node, Ref) else node.count * expanded_length(node.body)
    return total


def expand(tree: Behaviour) -> list[int]:
    """The flat block sequence (block numbers, 1-based) that the robot runs."""
    out: list[int] = []
    for node in tree:
        if isinstance(node, Ref):
            out.append(node.number)
        else:
            body = expand(node.body)
            out.extend(body * node.count)
    return out


def format_sequence(numbers: list[int] | tuple[int, ...]) -> str:
    """A flat sequence of block numbers as a behaviour string, ``B05B07B04``."""
    return "".join(f"B{n:02d}" for n in numbers)
