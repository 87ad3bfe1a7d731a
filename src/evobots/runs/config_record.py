"""What of a config decides a run's results, its sha256, and the first key in which two
such records differ, as the checkpoint's check of an edited config.toml names it."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from ..config import BaseConfig

#: Config keys that never change a run's results (where and how it executes), so an edit
#: to them is no edit of the run.
UNRESULTED_KEYS = {"run", "description", "evaluator", "store"}


def config_record(config: BaseConfig) -> tuple[dict[str, Any], str]:
    """What of ``config`` decides the results (everything but ``[run]`` and the
    description), as plain data, and the sha256 of its canonical JSON."""
    data = config.model_dump(mode="json", exclude=UNRESULTED_KEYS)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return data, hashlib.sha256(text.encode()).hexdigest()


def first_change(old: Any, new: Any, key: str = "") -> tuple[str, Any, Any] | None:
    """The first key (in ``old``'s order) whose value differs, as (key, old, new)."""
    if isinstance(old, dict) and isinstance(new, dict):
        for k in [*old, *(k for k in new if k not in old)]:
            found = first_change(old.get(k), new.get(k), f"{key}.{k}" if key else str(k))
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            found = first_change(a, b, f"{key}[{i}]")
            if found:
                return found
        return None
    return None if old == new and type(old) is type(new) else (key, old, new)


def shown_value(v: Any) -> str:
    """A config value as a message names it (``unset``, ``'text'``, JSON, a number)."""
    if v is None:
        return "unset"
    if isinstance(v, str):
        return repr(v)
    return json.dumps(v) if isinstance(v, list | dict | bool) else str(v)
