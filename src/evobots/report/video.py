"""Stills and videos of a recorded simulation (:class:`~evobots.sim.replay.Replay`): the
files a champion's media, ``evobots replay`` and the API write.

Frames are drawn by :mod:`.frames` (with :mod:`.overlays`' start marks) in a renderer of
:mod:`.renderer`, and encoded by :mod:`.encode`; this module puts them together.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..files import writable_file
from ..sim.replay import Replay
from .encode import (
    GIF_MAX_FPS,
    GIF_MAX_WIDTH,
    even_side,
    partial_path,
    video_path,
    writable_video,
    write_gif,
    write_mp4,
)
from .frames import Drawing, iter_frames, make_camera
from .renderer import open_or_say, open_renderer, renderer_for

# Drawing, make_camera, iter_frames, open_renderer and writable_video are imported from
# here by commands/ and the tests, as they were before the frames and encoders moved out.
__all__ = ["Drawing", "champion_media", "iter_frames", "make_camera", "open_renderer",
           "render_still", "render_video", "writable_video"]


def render_video(replay: Replay, path: Path, *, width: int = 640, height: int = 480,
                 renderer: Any = None) -> Path | None:
    """Write ``replay`` as a video; returns the path written, or None (one line) without GL."""
    replay.check()
    out = writable_video(path)
    gif = out.suffix.lower() == ".gif"
    stride = max(1, round(replay.fps / GIF_MAX_FPS)) if gif else 1
    if gif and width > GIF_MAX_WIDTH:
        width, height = GIF_MAX_WIDTH, max(1, round(height * GIF_MAX_WIDTH / width))
    width, height = even_side(width), even_side(height)
    with renderer_for(replay, width, height, renderer) as r:
        if r is None:
            return None
        frames = iter_frames(replay, r, range(0, replay.frames, stride))
        # Written aside and renamed when complete: an interrupted render (Ctrl-C) leaves no
        # truncated video that looks like a finished one.
        part = partial_path(out)
        try:
            if gif:
                write_gif(frames, part, replay.fps / stride)
            else:
                write_mp4(frames, part, replay.fps, (width, height))
            os.replace(part, out)
        except OSError as e:  # disk full, folder removed meanwhile; ffmpeg's broken pipe
            raise UserError(f"{out}: writing the video failed ({e})".splitlines()[0]) from None
        finally:
            part.unlink(missing_ok=True)
    return out


def render_still(replay: Replay, path: Path, frame: int | None = None, *, width: int = 640,
                 height: int = 480, renderer: Any = None) -> Path | None:
    """Write one frame (default: the middle one) as an image; None (one line) without GL."""
    import imageio.v3 as iio

    replay.check()
    n = replay.frames
    t = n // 2 if frame is None else frame
    if not -n <= t < n:
        raise ValueError(f"frame {frame}: the replay has {n} frames")
    path = writable_file(path)
    with renderer_for(replay, width, height, renderer) as r:
        if r is None:
            return None
        image = next(iter_frames(replay, r, [t % n]))
        try:
            iio.imwrite(path, image)
        except OSError as e:
            raise UserError(f"{path}: writing the picture failed ({e})".splitlines()[0]) from None
    return path


def champion_media(replay: Replay, out_dir: Path, basename: str = "champion",
                   quiet: bool = False, *, width: int = 640, height: int = 480,
                   video: bool = True) -> list[Path]:
    """``<basename>.png`` (mid-run still) and ``<basename>.mp4`` (or ``.gif``; not with
    ``video=False``) in ``out_dir``.

    Returns the files written; without GL, prints one line saying what to install and
    returns ``[]``.
    """
    replay.check()
    out_dir = Path(out_dir)
    clip = video_path(out_dir / f"{basename}.mp4")
    w, h = even_side(width), even_side(height)
    renderer = open_or_say(replay, w, h)
    if renderer is None:
        return []
    try:
        if not quiet and video:
            print(f"rendering {clip} ({replay.frames} frames, {w}x{h})", file=sys.stderr,
                  flush=True)
        still = render_still(replay, out_dir / f"{basename}.png", width=w, height=h,
                             renderer=renderer)
        if not video:
            moving = None
        elif clip.suffix == ".gif":
            renderer.close()
            renderer = None  # the GIF renders smaller frames with its own renderer
            moving = render_video(replay, clip, width=w, height=h)
        else:
            moving = render_video(replay, clip, width=w, height=h, renderer=renderer)
    finally:
        if renderer is not None:
            renderer.close()
    return [p for p in (still, moving) if p is not None]
