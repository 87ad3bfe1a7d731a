"""Where MuJoCo's warnings go: to stderr, and not at all for one individual's numerics.

MuJoCo's default handler also appends every warning to a ``MUJOCO_LOG.TXT`` in the current
directory, which would litter wherever a run is started; the package installs
:func:`route_warnings` when it is imported.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import mujoco

#: Warnings about one individual's numerics (see :func:`quiet_divergence`).
QUIET_WARNINGS = ("simulation is unstable", "Inertia matrix is too close to singular",
                  "Linesearch objective is not convex")


def _print_warning(message: str) -> None:
    print(f"MuJoCo warning: {message}", file=sys.stderr)


def route_warnings() -> None:
    """Send MuJoCo's warnings to stderr instead of stdout plus ``MUJOCO_LOG.TXT``; a
    handler the program installed itself is kept."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_print_warning)


@contextlib.contextmanager
def quiet_divergence() -> Iterator[None]:
    """Silence MuJoCo's warnings about one individual's numerics while simulating: divergence
    is read from the data and labels that individual ``unstable``, and an evolved body's
    near-singular inertia or non-convex line search is its own business, so a run of
    thousands of random bodies does not fill the terminal. Other warnings still print."""
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if any(m in message for m in QUIET_WARNINGS):
            return
        (previous or _print_warning)(message)

    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)
