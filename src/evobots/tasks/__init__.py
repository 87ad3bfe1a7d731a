"""Problems to evolve (x², OneMax, light-seeker, quadruped, creatures), one module each."""

from .registry import TASKS, get_task_class, task_names

__all__ = ["TASKS", "get_task_class", "task_names"]
