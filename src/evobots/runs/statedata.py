"""State as data: nested dicts of plain values and numpy arrays to one zip file and back.

A checkpoint is read from run directories that other people send, so reading one must never
run code: no pickle anywhere. :func:`encode` writes ``state.json`` (the plain values; each
array replaced by ``{"__ndarray__": "a0"}``, each non-finite float by ``{"__float__":
"inf"}``) and one ``.npy`` member per array (numpy's own format, written and read with
``allow_pickle=False``) into a zip, which ``np.load`` also reads as an ``.npz``. Floats go
through ``repr`` and back, so every value, the bit generator's state included, round-trips
exactly. Anything else (an object array, a class instance) is refused with a TypeError
naming its key, at save time.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from typing import Any

import numpy as np

#: The zip member holding the plain values.
STATE_MEMBER = "state.json"
ARRAY_KEY = "__ndarray__"
FLOAT_KEY = "__float__"
#: The first bytes of a zip file: how a data checkpoint is told from an older pickle.
ZIP_MAGIC = b"PK\x03\x04"


class StateDataError(ValueError):
    """A state file that is not what :func:`encode` writes (the message names the key)."""


def _plain(value: Any, arrays: dict[str, np.ndarray], key: str) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"{key}: an object array cannot be stored as data")
        name = f"a{len(arrays)}"
        arrays[name] = value
        return {ARRAY_KEY: name}
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{key}: key {k!r} is not a string")
            if k in (ARRAY_KEY, FLOAT_KEY):
                raise TypeError(f"{key}.{k}: a reserved key")
            out[k] = _plain(v, arrays, f"{key}.{k}" if key else k)
        return out
    if isinstance(value, list | tuple):
        return [_plain(v, arrays, f"{key}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else {FLOAT_KEY: repr(f)}
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"{key}: a {type(value).__name__} cannot be stored as data")


def encode(state: dict[str, Any]) -> bytes:
    """``state`` (plain values, lists, string-keyed dicts, numpy arrays) as zip bytes."""
    arrays: dict[str, np.ndarray] = {}
    plain = _plain(state, arrays, "")
    buf = io.BytesIO()
    # Stored, not deflated: a checkpoint is rewritten about once a second, and its time
    # belongs to the evolution.
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr(STATE_MEMBER, json.dumps(plain, separators=(",", ":"), allow_nan=False))
        for name, arr in arrays.items():
            with z.open(f"{name}.npy", "w") as f:
                # ascontiguousarray would make a 0-d array 1-d.
                flat = arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)
                np.lib.format.write_array(f, flat, allow_pickle=False)
    return buf.getvalue()


def _restore(value: Any, z: Any, key: str) -> Any:
    if isinstance(value, dict):
        if set(value) == {ARRAY_KEY}:
            name = value[ARRAY_KEY]
            if not isinstance(name, str) or name == STATE_MEMBER or name not in z.files:
                raise StateDataError(f"{key}: names no array stored in the file")
            return z[name]
        if set(value) == {FLOAT_KEY}:
            text = value[FLOAT_KEY]
            if text not in ("inf", "-inf", "nan"):
                raise StateDataError(f"{key}: {str(text)[:20]!r} is not inf, -inf or nan")
            return float(text)
        return {k: _restore(v, z, f"{key}.{k}" if key else k) for k, v in value.items()}
    if isinstance(value, list):
        return [_restore(v, z, f"{key}[{i}]") for i, v in enumerate(value)]
    return value


def decode(data: bytes) -> dict[str, Any]:
    """What :func:`encode` wrote; a :class:`StateDataError` (one line) for anything else.
    Nothing in the file can run code: JSON, and arrays read with ``allow_pickle=False``."""
    if not data.startswith(ZIP_MAGIC):
        raise StateDataError("not a zip of state data")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            if STATE_MEMBER not in z.files:
                raise StateDataError(f"no {STATE_MEMBER} in it")
            raw = z.zip.read(STATE_MEMBER)
            try:
                plain = json.loads(raw.decode())
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                raise StateDataError(f"{STATE_MEMBER}: not JSON ({e})") from None
            if not isinstance(plain, dict):
                raise StateDataError(f"{STATE_MEMBER}: not an object")
            out: dict[str, Any] = _restore(plain, z, "")
            return out
    except StateDataError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        # allow_pickle=False refuses an object array as a ValueError: reported, never loaded.
        raise StateDataError(str(e).splitlines()[0] if str(e) else type(e).__name__) from None
