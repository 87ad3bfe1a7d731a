"""The task registry: task names to their classes, imported lazily.

Lazy imports keep ``evobots run onemax`` from loading MuJoCo. A new task adds one line here
and a preset TOML in ``evobots/presets``.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from ..errors import UserError

if TYPE_CHECKING:
    from ..problem import Task

TASKS: dict[str, str] = {
    "x-squared": "evobots.tasks.x_squared:XSquared",
    "onemax": "evobots.tasks.onemax:OneMax",
    "quadruped-sine": "evobots.tasks.quadruped:QuadrupedSine",
    "light-seeker": "evobots.tasks.light_seeker:LightSeeker",
}


def task_names() -> list[str]:
    return sorted(TASKS)


def get_task_class(name: str) -> type[Task]:
    try:
        target = TASKS[name]
    except KeyError:
        raise UserError(f"task = {name!r}: must be one of {', '.join(task_names())}") from None
    module, cls = target.split(":")
    return getattr(import_module(module), cls)
