"""Writing rendered frames to a file: the video's name and format (H.264 mp4 through
imageio-ffmpeg's bundled ffmpeg, or a GIF when no ffmpeg can be found) and its encoders.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..files import writable_file

#: Output video formats; ``.mp4`` turns into ``.gif`` when no ffmpeg is found.
VIDEO_SUFFIXES = (".mp4", ".gif")
#: GIFs are a fallback: smaller frames and at most this frame rate keep them a few MB.
GIF_MAX_FPS = 15
GIF_MAX_WIDTH = 320


def ffmpeg_exe() -> str | None:
    """The ffmpeg binary imageio-ffmpeg would use (its bundled one, or $IMAGEIO_FFMPEG_EXE)."""
    try:
        import imageio_ffmpeg

        exe = str(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError):
        return None
    return exe if Path(exe).is_file() or shutil.which(exe) else None


def video_path(path: Path) -> Path:
    """The file :func:`render_video` will write for ``path`` (``.mp4`` -> ``.gif`` sans ffmpeg)."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise UserError(f"{path}: a video must end in {' or '.join(VIDEO_SUFFIXES)}")
    if path.suffix.lower() == ".mp4" and ffmpeg_exe() is None:
        return path.with_suffix(".gif")
    return path


def partial_path(out: Path) -> Path:
    """Where a video is written before it is renamed to ``out``."""
    return out.with_name(f".{out.stem}.partial{out.suffix}")


def writable_video(path: Path, flag: str = "") -> Path:
    """:func:`video_path` of ``path``, once a file can really be made there; else one
    :class:`UserError` line. The aside file (``.NAME.partial.mp4``) is created and removed
    now: a folder that looks writable but takes no new files (``/proc``, a read-only mount)
    would otherwise fail only inside ffmpeg, after the simulation, with ffmpeg's own lines."""
    out = writable_file(video_path(path), flag)
    part = partial_path(out)
    try:
        with open(part, "wb"):
            pass
    except OSError as e:
        name = f"{flag} {out}" if flag else str(out)
        raise UserError(f"{name}: cannot create a file there ({e.strerror or e})") from None
    part.unlink(missing_ok=True)
    return out


def write_mp4(frames: Iterator[np.ndarray], path: Path, fps: int, size: tuple[int, int]) -> None:
    """Encode ``frames`` as H.264 (yuv420p, so players everywhere take it) at ``path``."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(path), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p", quality=7,
        macro_block_size=2, ffmpeg_log_level="error",
    )
    writer.send(None)
    try:
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()


def gif_durations(n: int, fps: float) -> list[int]:
    """Per-frame GIF delays (ms) that keep ``fps`` on average: GIFs count in 10 ms steps,
    so a constant 66.7 ms (15 fps) would be stored as 60 ms and play 11 % fast."""
    ends = np.round(np.arange(n + 1) * 100.0 / fps) * 10  # frame end times, whole 10 ms
    return [int(d) for d in np.diff(ends)]


def write_gif(frames: Iterator[np.ndarray], path: Path, fps: float) -> None:
    """Write ``frames`` as a looping GIF at ``path``, at ``fps`` on average."""
    import imageio.v3 as iio

    stack = np.stack(list(frames))
    iio.imwrite(path, stack, extension=".gif", duration=gif_durations(len(stack), fps), loop=0)


def even_side(n: int) -> int:
    """``n`` rounded down to an even number of pixels, at least 2."""
    return max(2, n - n % 2)  # yuv420p needs even sides
