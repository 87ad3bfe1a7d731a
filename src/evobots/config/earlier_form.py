"""The earlier config form (``environment = NAME``, ``[ga]``, ``run.evaluator``, an
environment's renamed sections) translated into today's, with the keys ``--set`` gave."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from ..errors import UserError
from ..registry import ENVIRONMENTS, OPTIMIZERS
from .messages import blame

#: Keys of the earlier form that live elsewhere now: old dotted key -> new.
_MOVED = {"run.evaluator": "evaluator.kind", "run.address": "evaluator.address",
          "run.store": "store.kind"}


def _rename(keys: dict[str, str], old: str, new: str) -> None:
    """Rename ``old`` (and the keys below it) to ``new`` in a ``{key: option}`` map."""
    for k in list(keys):
        if k == old or k.startswith(old + "."):
            keys[new + k[len(old):]] = keys.pop(k)


def upgrade(data: dict[str, Any], source: str, set_keys: Mapping[str, str] | None = None
            ) -> tuple[dict[str, Any], dict[str, str]]:
    """A raw config of the earlier form (or a mix: a file of today's form with ``--set
    ga.population=...``) in today's form, and ``set_keys`` with its keys renamed alike.

    ``environment = NAME`` becomes ``[environment] kind = NAME``; ``optimizer = NAME`` and
    the section named after the optimizer (``[ga]``) become ``[optimizer]``; ``run.evaluator``,
    ``run.address`` and ``run.store`` move to ``[evaluator]`` and ``[store]``; an
    environment's renamed sections and keys (its ``renamed``) move to their new names.
    Today's form comes back unchanged (the data is copied, never changed in place).
    """
    data = copy.deepcopy(data)
    keys = dict(set_keys or {})

    def fail(key: str, msg: str) -> UserError:
        return UserError(f"{blame([key], keys) or source}: {msg}")

    env = data.get("environment")
    if isinstance(env, str):
        data["environment"] = {"kind": env}
        _rename(keys, "environment", "environment.kind")
    opt = data.get("optimizer", {})
    if isinstance(opt, str):
        opt = {"kind": opt}
        _rename(keys, "optimizer", "optimizer.kind")
    if isinstance(opt, dict):
        kind = opt.get("kind")
        for name in OPTIMIZERS.names():
            legacy = data.get(name)
            if not isinstance(legacy, dict):
                continue
            if kind is not None and kind != name:
                mine = [k for k in keys if k.startswith(name + ".")]
                if "optimizer.kind" in keys and not mine:
                    # The file's keys for the optimizer the command line has swapped out.
                    del data[name]
                    continue
                bad = mine[0] if mine else f"{name}.{next(iter(legacy), '')}".rstrip(".")
                raise fail(bad, f"{bad}: the optimizer is {kind} (optimizer.kind); its keys "
                                f"go in [optimizer]")
            kind = opt["kind"] = name
            for k, v in data.pop(name).items():
                # Today's key wins over the earlier form's, unless that came from --set.
                if k not in opt or f"{name}.{k}" in keys:
                    opt[k] = v
            _rename(keys, name, "optimizer")
        if opt or "optimizer" in data:
            data["optimizer"] = opt
    for old, new in _MOVED.items():
        _move(data, old, new, keys)
        _rename(keys, old, new)
    env_name = data.get("environment", {}).get("kind") if isinstance(
        data.get("environment"), dict) else None
    if isinstance(env_name, str) and env_name in ENVIRONMENTS:
        for old, new in getattr(ENVIRONMENTS.get(env_name), "renamed", {}).items():
            _move(data, old, new, keys)
            _rename(keys, old, new)
    return data, keys


def _move(data: dict[str, Any], old: str, new: str, keys: Mapping[str, str]) -> None:
    """Move the value at dotted key ``old`` to ``new`` (merged into a section there: today's
    keys win over the earlier form's, unless those came from the command line, ``keys``)."""
    *path, last = old.split(".")
    node: Any = data
    for part in path:
        node = node.get(part) if isinstance(node, dict) else None
    if not isinstance(node, dict) or last not in node:
        return
    value = node.pop(last)
    *path, last = new.split(".")
    dest: Any = data
    for part in path:
        dest = dest.setdefault(part, {}) if isinstance(dest, dict) else None
    if not isinstance(dest, dict):
        return
    if isinstance(value, dict) and isinstance(dest.get(last), dict):
        for k, v in value.items():
            if k not in dest[last] or f"{old}.{k}" in keys:
                dest[last][k] = v
    elif last not in dest or old in keys:
        dest[last] = value
