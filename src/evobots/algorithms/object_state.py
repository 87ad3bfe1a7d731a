"""A library object's attributes as data, and back into a freshly built twin of it.

pyribs keeps an archive's and an emitter's whole state in plain attributes (numpy arrays,
numbers, generators, nested objects of its own) and offers pickling as the only way to
save them; a checkpoint must never hold a pickle. :func:`snapshot` walks an object's
``__dict__`` and keeps what is data, tagged so that it reads back exactly (a numpy scalar
stays one, a tuple stays a tuple, a generator keeps its bit generator's state);
:func:`restore` writes such a snapshot into an object built the same way, attribute by
attribute. What is not data (a module, a KD-tree, a dtype) is left out: it is rebuilt by
the constructor and never changes after it. Objects named in ``skip`` (the archive an
emitter points at, the optimizer's own generator) are left out too and kept as the twin
has them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

#: The packages whose objects are walked into (anything else that is not data is left out).
WALKED = ("ribs.", "evobots.")


def _encode(value: Any, skip: set[int]) -> Any:
    """``[tag, data]`` for one value, or None when it is not data."""
    if id(value) in skip:
        return None
    if isinstance(value, np.ndarray):
        return None if value.dtype.hasobject else ["a", value.copy()]
    if isinstance(value, np.generic):
        return ["s", np.asarray(value)]
    if value is None or isinstance(value, bool | int | float | str):
        return ["p", value]
    if isinstance(value, np.random.Generator):
        return ["g", value.bit_generator.state]
    if isinstance(value, list | tuple):
        items = [_encode(v, skip) for v in value]
        if any(i is None for i in items):
            return None
        return ["l" if isinstance(value, list) else "t", items]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            return None
        enc = {k: _encode(v, skip) for k, v in value.items()}
        if any(v is None for v in enc.values()):
            return None
        return ["d", enc]
    if type(value).__module__.startswith(WALKED) and hasattr(value, "__dict__"):
        return ["o", snapshot(value, skip)]
    return None


def snapshot(obj: Any, skip: Iterable[Any] | set[int] = ()) -> dict[str, Any]:
    """``obj``'s attributes that are data, tagged (see :func:`restore`)."""
    ids = skip if isinstance(skip, set) else {id(s) for s in skip}
    out: dict[str, Any] = {}
    for name, value in vars(obj).items():
        enc = _encode(value, ids)
        if enc is not None:
            out[name] = enc
    return out


def _decode(enc: Any, current: Any, where: str) -> Any:
    tag, data = enc
    if tag == "a":
        return np.array(data)
    if tag == "s":
        return np.asarray(data)[()]
    if tag == "p":
        return data
    if tag == "g":
        if not isinstance(current, np.random.Generator):
            raise ValueError(f"{where}: not a generator in this version of the library")
        current.bit_generator.state = data
        return current
    if tag in ("l", "t"):
        seq = current if isinstance(current, list | tuple) and len(current) == len(data) else None
        items = [_decode(v, None if seq is None else seq[i], f"{where}[{i}]")
                 for i, v in enumerate(data)]
        return items if tag == "l" else tuple(items)
    if tag == "d":
        old: dict[str, Any] = current if isinstance(current, dict) else {}
        return {k: _decode(v, old.get(k), f"{where}.{k}") for k, v in data.items()}
    if tag == "o":
        if current is None or not hasattr(current, "__dict__"):
            raise ValueError(f"{where}: no such object in this version of the library")
        restore(current, data, where)
        return current
    raise ValueError(f"{where}: unknown tag {tag!r}")


def restore(obj: Any, snap: dict[str, Any], where: str = "state") -> None:
    """Write a :func:`snapshot` into ``obj``, built as the saved one was (its nested
    objects and generators are updated in place, everything else replaced)."""
    attrs = vars(obj)
    for name, enc in snap.items():
        if not (isinstance(enc, list) and len(enc) == 2):
            raise ValueError(f"{where}.{name}: not a tagged value")
        attrs[name] = _decode(enc, attrs.get(name), f"{where}.{name}")
