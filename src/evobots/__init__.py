"""evobots: evolutionary robotics with genetic algorithms and CGP, tested in physics simulation."""

from ._gl import configure as _configure_gl

# Before anything imports mujoco: it reads MUJOCO_GL once, at import (see evobots._gl).
_configure_gl()

__version__ = "0.1.0"
