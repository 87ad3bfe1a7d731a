"""Checking the worlds a backend is handed: its own kind, one for all individuals or one each.

:meth:`Backend.simulate <evobots.sim.backend.Backend.simulate>` takes one world for the whole
batch or one per individual; every backend turns that into a list of its own worlds the
same way, with the same messages.
"""

from __future__ import annotations

from typing import TypeVar

from .backend import World

W = TypeVar("W", bound=World)


def own_world(world: World, kind: type[W], engine: str) -> W:
    """``world`` when it is one of ``kind``, the worlds of the backend named ``engine``."""
    if not isinstance(world, kind):
        raise TypeError(f"the {engine} backend cannot simulate a {type(world).__name__}")
    return world


def per_individual(worlds: World | list[World], n: int, kind: type[W],
                   engine: str) -> list[W]:
    """One world of ``kind`` per individual of an ``n``-row batch: ``worlds`` itself when
    it is a list (of exactly ``n``), else the one world ``n`` times."""
    ws = [own_world(w, kind, engine)
          for w in (worlds if isinstance(worlds, list) else [worlds] * n)]
    if len(ws) != n:
        raise ValueError(f"{len(ws)} worlds for {n} individuals")
    return ws
