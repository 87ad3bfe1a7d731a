"""JSON round trips for the frozen dataclasses that describe a world (body plans, terrains).

A class that derives from :class:`JsonDataclass` gets ``to_dict`` / ``to_json`` and
``from_dict`` / ``from_json``: pydantic dumps the dataclass and its nested dataclasses to
plain JSON values and rebuilds them, so each class's own ``__post_init__`` checks run again
on the way back (a bad field is a ``pydantic.ValidationError``, a ``ValueError``).
"""

from __future__ import annotations

import json
from typing import Any, Self, TypeVar, cast

from pydantic import TypeAdapter

_T = TypeVar("_T")


class JsonDataclass:
    """Mixin for a dataclass that round-trips through JSON exactly (replays and robot.json
    carry the very plan and terrain that ran)."""

    __slots__ = ()

    def to_dict(self) -> dict[str, Any]:
        return cast(dict[str, Any], _adapter(type(self)).dump_python(self, mode="json"))

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """An instance from :meth:`to_dict` output; pydantic rebuilds the nested dataclasses
        and their checks run (a ``pydantic.ValidationError``, a ``ValueError``, names the
        part)."""
        return _adapter(cls).validate_python(data)

    @classmethod
    def from_json(cls, text: str) -> Self:
        return cls.from_dict(json.loads(text))


#: One adapter per class, made on first use: building the schema costs far more than one dump
#: or validation (a plain dict, as ``functools.cache`` types its key as ``Hashable``, which
#: mypy does not see a class as).
_ADAPTERS: dict[type[Any], TypeAdapter[Any]] = {}


def _adapter(cls: type[_T]) -> TypeAdapter[_T]:
    if cls not in _ADAPTERS:
        _ADAPTERS[cls] = TypeAdapter(cls)
    return _ADAPTERS[cls]
