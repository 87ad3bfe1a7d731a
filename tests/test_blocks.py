"""Behaviour blocks (seed 000): block sets, the repetition grammar, parser and formatter."""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evobots.controllers.blocks import (
    EXAMPLE,
    LIGHT_GA,
    MAX_BLOCK,
    MAX_DEPTH,
    MAX_EXPANDED,
    MAX_REPEAT,
    SCOUT_ROM,
    BehaviourError,
    Ref,
    Repeat,
    expand,
    expanded_length,
    format_behaviour,
    format_sequence,
    get_block_set,
    parse_behaviour,
)
from evobots.errors import UserError

# ---------------------------------------------------------------------------- block sets
SEED_BREEDING = ["Straight line", "Circle", "Turn right", "Turn left", "Search light spot",
                 "Search dark spot", "Bug dance"]
SEED_MODELLING = ["Straight line", "Zig zag", "Turn right", "Turn left", "Turn right and back",
                  "Turn left back and forth", "Drive and turn back and forth", "Random turns",
                  "Random zig zag", "Seek bright light"]


def test_block_sets_are_the_seeds_lists():
    assert [b.name for b in LIGHT_GA.blocks] == SEED_BREEDING
    assert [b.name for b in SCOUT_ROM.blocks] == SEED_MODELLING
    assert [b.name for b in EXAMPLE.blocks] == ["Seek", "Drive straight",
                                                "Stop when bright enough"]
    for bs in (LIGHT_GA, SCOUT_ROM, EXAMPLE):
        assert [b.number for b in bs.blocks] == list(range(1, len(bs) + 1))
        assert [b.code for b in bs.blocks] == [f"B{i:02d}" for i in range(1, len(bs) + 1)]
    assert LIGHT_GA.number_of("search light spot") == 5
    assert SCOUT_ROM.number_of("Seek bright light") == 10
    # The seed's generated program: every block runs for Arg2 = 200 ticks (2 s).
    assert {b.ticks for b in LIGHT_GA.blocks} == {200}


def test_unknown_block_set_is_a_user_error():
    with pytest.raises(UserError, match="unknown block set 'nope'"):
        get_block_set("nope")
    assert get_block_set("scout-rom") is SCOUT_ROM


# ---------------------------------------------------------------------------- grammar
@pytest.mark.parametrize(("text", "canonical", "n"), [
    ("B1B2", "B01B02", 2),
    ("B1{B2}6", "B01{B02}6", 7),
    ("{B1{B2}3}2", "{B01{B02}3}2", 8),
    ("{B1{B3B2}3}2", "{B01{B03B02}3}2", 14),
    (" { b1 { B03 B2 } 3 } 2 ", "{B01{B03B02}3}2", 14),
    ("B05B07B04B03B06B04", "B05B07B04B03B06B04", 6),
])
def test_the_seeds_examples_parse_to_canonical_form(text, canonical, n):
    tree = parse_behaviour(text)
    assert format_behaviour(tree) == canonical
    assert parse_behaviour(canonical) == tree
    assert expanded_length(tree) == len(expand(tree)) == n


def test_nested_repetition_expands_to_14_blocks():
    seq = expand(parse_behaviour("{B1{B3B2}3}2"))
    assert seq == [1, 3, 2, 3, 2, 3, 2] * 2
    assert format_sequence(seq) == "B01B03B02B03B02B03B02" * 2


def test_b1_and_b01_name_the_same_block():
    assert parse_behaviour("B1") == parse_behaviour("B01") == parse_behaviour("b001") \
        == (Ref(1),)
    assert parse_behaviour("{B1B2}2") == parse_behaviour("{B01B02}02")
    assert parse_behaviour("B10", SCOUT_ROM) == (Ref(10),)


@pytest.mark.parametrize(("text", "message"), [
    ("B1B2B3}", "unexpected '}' at column 7"),
    ("{B1{B3B2}3", "unclosed '{' at column 1: expected '}' at column 11"),
    ("", "empty behaviour: expected a block such as B01 at column 1"),
    ("   ", "empty behaviour: expected a block such as B01 at column 1"),
    ("B", "expected a block number after 'B' at column 2"),
    ("B1x", "unexpected 'x' at column 3"),
    ("B0", "block numbers start at B1 at column 1"),
    ("B2{}3", "empty repetition '{}' at column 3"),
    ("{B1}", "expected a repeat count after '}' at column 5"),
    ("{B1}0", "repeat count 0 must be in 1..999 at column 5"),
    ("B1\nB2", None),
])
def test_errors_are_one_line_with_a_column(text, message):
    if message is None:  # newlines are whitespace, not errors
        assert parse_behaviour(text) == (Ref(1), Ref(2))
        return
    with pytest.raises(BehaviourError) as e:
        parse_behaviour(text)
    assert str(e.value) == message
    assert isinstance(e.value, UserError)  # the CLI prints it as one line, exit 2


def test_blocks_must_exist_in_the_chosen_set():
    with pytest.raises(BehaviourError, match=r"no block B08 in light-ga \(B01-B07\) at column 3"):
        parse_behaviour("B1B8", LIGHT_GA)
    assert parse_behaviour("B1B8", SCOUT_ROM) == (Ref(1), Ref(8))
    with pytest.raises(BehaviourError, match=r"no block B04 in example"):
        parse_behaviour("{B1B4}2", EXAMPLE)


def test_limits_on_depth_and_size():
    deep = "{" * (MAX_DEPTH + 1) + "B1" + "}2" * (MAX_DEPTH + 1)
    with pytest.raises(BehaviourError, match=f"nested deeper than {MAX_DEPTH} at column "
                                             f"{MAX_DEPTH + 1}$"):
        parse_behaviour(deep)
    # As deep as allowed parses (count 1 keeps it small).
    ok = parse_behaviour("{" * MAX_DEPTH + "B1" + "}1" * MAX_DEPTH)
    assert expand(ok) == [1]
    with pytest.raises(BehaviourError, match=r"^\{\{B1\}999\}2 expands to 1998 blocks; at most "
                                             f"{MAX_EXPANDED} are allowed"):
        parse_behaviour("{{B1}999}2")
    ok = parse_behaviour("{{B1}10}100")
    assert expanded_length(ok) == 1000 <= MAX_EXPANDED
    # A long behaviour is quoted cut short, so the message stays one short line.
    with pytest.raises(BehaviourError, match=r"^(B1){18}B\.\.\. expands to "
                                             f"{MAX_EXPANDED + 1} blocks; at most {MAX_EXPANDED} "
                                             rf"are allowed \(column {2 * MAX_EXPANDED + 1}\)$"):
        parse_behaviour("B1" * (MAX_EXPANDED + 1))
    # 1 + 999 blocks fit; B3, at column 11, is the 1001st.
    with pytest.raises(BehaviourError, match=r"1002 blocks.*\(column 11\)$"):
        parse_behaviour("B1 {B2}999B3B4")
    # Newlines (any whitespace) in a quoted behaviour become spaces: still one line.
    with pytest.raises(BehaviourError) as e:
        parse_behaviour("B1\n{B2}999\u2028B3")
    assert str(e.value) == (f"B1 {{B2}}999 B3 expands to 1001 blocks; at most {MAX_EXPANDED} "
                            "are allowed (column 12)")


def test_huge_counts_and_numbers_are_refused_at_once():
    # 999 ** 32 blocks: refused from the tree's size, without expanding it or printing a
    # 96-digit number.
    huge = "{" * MAX_DEPTH + "B1" + f"}}{MAX_REPEAT}" * MAX_DEPTH
    with pytest.raises(BehaviourError) as e:
        parse_behaviour(huge)
    assert str(e.value) == (f"{huge[:37]}... expands to over a million blocks; at most "
                            f"{MAX_EXPANDED} are allowed (column 1)")
    with pytest.raises(BehaviourError) as e:
        parse_behaviour("{{{B1}999}999}999")
    assert str(e.value) == ("{{{B1}999}999}999 expands to over a million blocks; at most "
                            f"{MAX_EXPANDED} are allowed (column 1)")
    with pytest.raises(BehaviourError, match=f"repeat count 999999999... must be in "
                                             f"1..{MAX_REPEAT} at column 5$"):
        parse_behaviour("{B1}" + "9" * 10_000)  # beyond int()'s 4300-digit limit
    with pytest.raises(BehaviourError, match=f"repeat count 1000 must be in 1..{MAX_REPEAT}"):
        parse_behaviour("{B1}1000")
    # Block numbers: never silently changed, whatever their length.
    with pytest.raises(BehaviourError, match=f"no block B100: block numbers go up to "
                                             f"B{MAX_BLOCK} at column 3$"):
        parse_behaviour("B1B100")
    with pytest.raises(BehaviourError, match=r"no block B999999999\.\.\.: "):
        parse_behaviour("B" + "9" * 10_000)
    assert parse_behaviour("B99") == (Ref(99),) and parse_behaviour("B0099") == (Ref(99),)
    # Long inputs are refused in one pass, not hung on.
    with pytest.raises(BehaviourError, match="nested deeper"):
        parse_behaviour("{" * 200_000)
    with pytest.raises(BehaviourError, match="expands to 100000 blocks"):
        parse_behaviour("B1" * 100_000)


@pytest.mark.parametrize(("text", "message"), [
    ("B\u0663", "expected a block number after 'B' at column 2"),  # Arabic-Indic 3
    ("{B1}\uff13", "expected a repeat count after '}' at column 5"),  # fullwidth 3
    ("B1\U0001f916", "unexpected '\U0001f916' at column 3"),
    ("B1\x00", "unexpected '\\x00' at column 3"),
    ("B1\u200b", "unexpected '\\u200b' at column 3"),  # zero-width space: not a space
    ("\u2003B1\u00a0B2", None),  # em space and no-break space are spaces
])
def test_unicode_digits_and_controls(text, message):
    if message is None:
        assert parse_behaviour(text) == (Ref(1), Ref(2))
        return
    with pytest.raises(BehaviourError) as e:
        parse_behaviour(text)
    assert str(e.value) == message
    assert str(e.value).isprintable()


# ---------------------------------------------------------------------------- properties
def _trees(max_leaves: int = 12) -> st.SearchStrategy:
    leaf = st.builds(Ref, st.integers(1, 10))

    def nest(children: st.SearchStrategy) -> st.SearchStrategy:
        body = st.lists(children, min_size=1, max_size=3).map(tuple)
        return st.builds(Repeat, body, st.integers(1, 3))

    node = st.recursive(leaf, nest, max_leaves=max_leaves)
    return st.lists(node, min_size=1, max_size=4).map(tuple)


@given(_trees())
@settings(max_examples=200, deadline=None)
def test_format_parse_round_trip(tree):
    text = format_behaviour(tree)
    back = parse_behaviour(text)
    assert back == tree
    assert format_behaviour(back) == text  # canonical: formatting is a fixed point
    assert len(expand(back)) == expanded_length(tree)
    # Spelling variants (B1 for B01, spaces) parse to the same tree.
    loose = re.sub(r"B0(\d)", r"b\1", text).replace("}", " } ")
    assert parse_behaviour(loose) == tree


_COLUMN = re.compile(r"(?: at column |\(column )(\d+)")


def _check_clean(text: str) -> None:
    for blocks in (None, LIGHT_GA):
        _check_clean_with(text, blocks)


def _check_clean_with(text: str, blocks) -> None:
    try:
        tree = parse_behaviour(text, blocks)
    except BehaviourError as e:
        msg = str(e)
        assert "\n" not in msg and "\r" not in msg and msg.isprintable(), repr(msg)
        cols = [int(c) for c in _COLUMN.findall(msg)]
        assert cols, msg
        assert all(1 <= c <= len(text) + 1 for c in cols), (text, msg)
        assert e.column == cols[-1]
    else:
        canonical = format_behaviour(tree)
        assert parse_behaviour(canonical, blocks) == tree
        assert format_behaviour(parse_behaviour(canonical)) == canonical


@given(st.text(alphabet="Bb{}0123456789 x\n\t", max_size=40))
@settings(max_examples=400, deadline=None)
def test_fuzz_grammar_alphabet_never_crashes(text):
    _check_clean(text)


@given(st.text(max_size=40))
@settings(max_examples=300, deadline=None)
def test_fuzz_any_text_never_crashes(text):
    _check_clean(text)


# Pieces of near-valid input mixed with the awkward: unicode digits and spaces, controls, a
# lone surrogate, emoji, numbers far past every limit.
_TOKENS = st.sampled_from([
    "{", "}", "{", "}", "B", "b", "B1", "B01", "B7", "B10", "B99", "B100", "0", "1", "2",
    "999", "1000", "9" * 40, "0" * 12 + "3", " ", "\t", "\n", "\r", "\u2003", "\u00a0",
    "\u200b", "\x00", "\x1b", "\x7f", "\u0663", "\uff13", "\u00b2", "\ud800",
    "\U0001f916", "\u00e9", "B\u0301",
])


@given(st.lists(_TOKENS, max_size=60).map("".join))
@settings(max_examples=400, deadline=None)
def test_fuzz_tokens_never_crash(text):
    _check_clean(text)


@given(st.integers(0, 3 * MAX_DEPTH), st.integers(1, 10**12), st.booleans())
@settings(max_examples=60, deadline=None)
def test_fuzz_deep_nesting_and_huge_counts(depth, count, close):
    text = "{" * depth + "B1" + (f"}}{count}" * depth if close else "")
    _check_clean(text)
