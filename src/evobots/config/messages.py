"""One-line config errors: a pydantic validation error described by its key, value and
what is allowed, and blamed on the option (``--set``...) that set the key."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, ValidationError


def _field_info(model: type[BaseModel], loc: tuple[Any, ...]) -> Any:
    cur: Any = model
    info = None
    for part in loc:
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            return None
        info = cur.model_fields.get(str(part))
        if info is None:
            return None
        cur = info.annotation
    return info


#: A bound this large is a storage limit (int64), not a choice worth quoting to the user.
_HUGE = 2**53


def _allowed(model: type[BaseModel], loc: tuple[Any, ...], too_low: bool) -> str | None:
    info = _field_info(model, loc)
    if info is None:
        return None
    lo: Any = None
    hi: Any = None
    lo_open = hi_open = False
    for m in info.metadata:
        if isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, Le):
            hi = m.le
        elif isinstance(m, Lt):
            hi, hi_open = m.lt, True
    if too_low and hi is not None and abs(hi) >= _HUGE:
        hi = None
    if not too_low and lo is not None and abs(lo) >= _HUGE:
        lo = None
    if lo is not None and hi is not None:
        left, right = "(" if lo_open else "[", ")" if hi_open else "]"
        return f"must be in {left}{_num(lo)}, {_num(hi)}{right}"
    if lo is not None:
        return f"must be {'>' if lo_open else '>='} {_num(lo)}"
    if hi is not None:
        return f"must be {'<' if hi_open else '<='} {_num(hi)}"
    return None


def _num(x: Any) -> str:
    return str(int(x)) if isinstance(x, float) and x.is_integer() else str(x)


def _section_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    cur: Any = model
    for part in loc:
        info = cur.model_fields.get(str(part)) if hasattr(cur, "model_fields") else None
        if info is None:
            return []
        cur = info.annotation
    return sorted(cur.model_fields) if hasattr(cur, "model_fields") else []


def fmt_value(v: Any) -> str:
    """A value as a message shows it: strings quoted, a section as ``{...}``, TOML bools."""
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, dict):
        return "{...}"
    return str(v).lower() if isinstance(v, bool) else str(v)


_TYPE_TAGS = {"int", "float", "str", "bool", "none", "list", "dict"}


def format_key(loc: Iterable[str | int]) -> str:
    """``("light", "positions", 0)`` -> ``light.positions[0]``."""
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def describe_error(err: ValidationError, model: type[BaseModel]) -> tuple[str, str]:
    """(key, one-line message) for the first error of a validation failure.

    The key is where pydantic found the error: for a model validator (a check across keys)
    that is its section, and the message names the keys themselves.
    """
    e = err.errors()[0]
    # Drop pydantic's union/literal branch tags (``literal['a']``, ``float``) from the location.
    loc = tuple(
        p for p in e["loc"] if not (isinstance(p, str) and ("[" in p or p in _TYPE_TAGS))
    )
    key = format_key(loc)
    typ = e["type"]
    if typ == "extra_forbidden":
        allowed = _section_keys(model, loc[:-1])
        hint = f" (allowed: {', '.join(allowed)})" if allowed else ""
        given = e.get("input")
        named = key if isinstance(given, dict) else f"{key} = {fmt_value(given)}"
        return key, f"{named}: unknown key{hint}"
    if typ == "missing":
        return key, f"{key}: required key is missing"
    value = fmt_value(e.get("input"))
    if typ in {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}:
        msg = _allowed(model, loc, too_low=typ.startswith("greater")) or e["msg"]
    elif typ == "literal_error":
        msg = "must be one of " + e["ctx"]["expected"].replace("'", "").replace(" or ", ", ")
    elif typ == "value_error":
        # Our own validators already phrase the whole line.
        return key, str(e["ctx"]["error"])
    else:
        msg = e["msg"][0].lower() + e["msg"][1:]
    return key, (f"{key} = {value}: {msg}" if key else msg)



#: A dotted key named in a message (``optimizer.population``, ``light.positions[1]``).
NAMED_KEY = re.compile(r"(?<![\w.])[a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)+(?:\[\d+\])*")


def _key_parts(key: str) -> tuple[str, ...]:
    """``light.positions[0]`` -> ``("light", "positions", "[0]")``: comparable prefixes."""
    return tuple(p for p in re.split(r"\.|(?=\[)", key) if p)


def blame(keys: Iterable[str], set_keys: Mapping[str, str]) -> str | None:
    """The option (``--set``...) that set one of ``keys``, a parent or a child of one."""
    wanted = [_key_parts(k) for k in keys if k]
    for key, option in reversed(list(set_keys.items())):
        mine = _key_parts(key)
        for k in wanted:
            n = min(len(k), len(mine))
            if k[:n] == mine[:n]:
                return option
    return None
