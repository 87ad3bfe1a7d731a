"""Offscreen MuJoCo renderers for drawing replays, and the one line said instead of a
traceback when no OpenGL context can be made.

Frames come from ``mujoco.Renderer`` offscreen, so this runs headless: ``import evobots``
has already pointed ``MUJOCO_GL`` at EGL or OSMesa (see :mod:`evobots._gl`). When no OpenGL
context can be made at all, each entry point of :mod:`.video` prints one line saying what
to install and returns nothing instead of raising, so a run still finishes without media.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from .. import _gl
from ..sim.replay import Replay
from .frames import drawing_model

#: Caps on software GL, where MuJoCo's defaults (4x multisampling, a 4096² shadow map
#: redrawn every frame) are most of the cost of a frame; these caps about halve the time
#: per frame of the quadruped at 640x480 and look the same at that size.
SOFTWARE_SAMPLES = 2
SOFTWARE_SHADOW = 2048


class NoGL(RuntimeError):
    """No OpenGL context could be made for offscreen rendering; ``str()`` says what to do."""


#: Set after the first failed context: MuJoCo can abort the process if asked again after
#: a failed ``mjr_makeContext``, so one failure holds for the rest of the process.
_gl_failed: str | None = None
#: Whether the one line about a refused MUJOCO_GL value was printed (once per process).
_refused_told = False


@contextlib.contextmanager
def _native_stderr_captured() -> Iterator[list[str]]:
    """Collect what C libraries (Mesa, GLFW) write to fd 2, so failures stay one line."""
    out: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real fd 2 (embedded interpreters)
        yield out
        return
    with tempfile.TemporaryFile() as buf:
        os.dup2(buf.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            buf.seek(0)
            out.append(buf.read().decode(errors="replace"))


def open_renderer(model: Any, width: int, height: int) -> Any:
    """A ``mujoco.Renderer`` of ``width`` x ``height``; raises :class:`NoGL` without GL.

    ``model``: an ``MjModel``, or a :class:`Replay` to draw (its :func:`drawing_model`).

    Render-only settings of the model change in place: the offscreen framebuffer grows to
    the asked size, a model without lights gets a brighter headlight, and on software GL
    (Mesa's llvmpipe, the headless case) antialiasing and the shadow map are capped at
    :data:`SOFTWARE_SAMPLES` and :data:`SOFTWARE_SHADOW`.
    """
    global _gl_failed, _refused_told
    note = _gl.refused_note()
    if note and not _refused_told:
        print(f"evobots: {note}", file=sys.stderr, flush=True)
        _refused_told = True
    if _gl_failed is None and _gl.CHOICE is not None and _gl.CHOICE.how == "none":
        # Nothing to try: GLFW without a display only prints noise before failing.
        _gl_failed = _gl.install_hint()
    if _gl_failed is not None:
        raise NoGL(_gl_failed)
    _gl.configure()  # a no-op when the MuJoCo backend already chose, before importing mujoco
    import mujoco

    if isinstance(model, Replay):
        model = drawing_model(model)
    glob = model.vis.global_
    glob.offwidth = max(int(glob.offwidth), width)
    glob.offheight = max(int(glob.offheight), height)
    if model.nlight == 0:
        # Only MuJoCo's dim default headlight would light the scene: brighten it.
        head = model.vis.headlight
        head.ambient[:] = np.maximum(head.ambient, 0.35)
        head.diffuse[:] = np.maximum(head.diffuse, 0.6)
    renderer = None
    with _native_stderr_captured() as native, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            renderer = mujoco.Renderer(model, height=height, width=width)
            quality = model.vis.quality
            if _software_gl() and (quality.offsamples > SOFTWARE_SAMPLES
                                   or quality.shadowsize > SOFTWARE_SHADOW):
                # The context is sized from these settings when it is made: make it again.
                renderer.close()
                quality.offsamples = min(int(quality.offsamples), SOFTWARE_SAMPLES)
                quality.shadowsize = min(int(quality.shadowsize), SOFTWARE_SHADOW)
                renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception:  # ImportError, RuntimeError, mujoco.FatalError, GLFW errors...
            renderer = None
    if renderer is None:
        _gl_failed = _gl.install_hint()
        raise NoGL(_gl_failed)
    if native and native[0].strip():
        sys.stderr.write(native[0])  # it worked: pass on whatever the driver said
    return renderer


def _software_gl() -> bool:
    """Whether the current OpenGL context is a CPU rasteriser (llvmpipe, softpipe...)."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER) or b""
    except Exception:  # PyOpenGL missing or no current context: assume a GPU
        return False
    text = name.decode(errors="replace").lower() if isinstance(name, bytes) else str(name)
    return any(k in text for k in ("llvmpipe", "softpipe", "swrast", "software"))


def open_or_say(replay: Replay, width: int, height: int) -> Any:
    """:func:`open_renderer` on ``replay``, or None after one line saying what to install:
    media are optional, so no GL is no traceback."""
    try:
        return open_renderer(replay, width, height)
    except NoGL as e:
        print(f"evobots: no video: {e}", file=sys.stderr, flush=True)
        return None


@contextlib.contextmanager
def renderer_for(replay: Replay, width: int, height: int,
                 renderer: Any = None) -> Iterator[Any]:
    """The given renderer (checked against the size), or a new one closed afterwards.

    Yields None, after the one-line message, when no GL context can be made.
    """
    if renderer is not None:
        if (renderer.width, renderer.height) != (width, height):
            raise ValueError(f"renderer is {renderer.width}x{renderer.height}, "
                             f"the picture {width}x{height}")
        yield renderer
        return
    own = open_or_say(replay, width, height)
    if own is None:
        yield None
        return
    try:
        yield own
    finally:
        own.close()
