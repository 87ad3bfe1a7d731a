"""Where a report may write its files, and writing each one whole: never over a run's or a
sweep's own files, nor over a file no report wrote unless forced.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from ..runs.store import OWNED, RunStore
from .html_blocks import CSS, GENERATOR
from .sweep_data import SUMMARY_HEADS, SweepData, summary_csv

#: What a sweep folder holds besides its runs: the sweep's record, identity, results
#: database, tables and plots (``fitness-vs-*.png`` too), and lock and temporary files.
SWEEP_OWNED = ("sweep.json", "sweep-id.json", "results.db", "results.db-wal", "results.db-shm",
               "results.db-journal", "table.md", "table.csv", "fitness.png")
FILE_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
              (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a named pipe"),
              (stat.S_ISSOCK, "a socket"))


@dataclass(frozen=True)
class Target:
    """One file a report writes: what it is (for messages), where, and its kind."""

    what: str
    path: Path
    kind: str  # "page", "markdown" or "csv"


def summary_paths(out: Path) -> tuple[Path, Path]:
    """A sweep page's summaries, named after it: ``NAME.summary.md`` and
    ``NAME.summary.csv`` beside ``NAME.html``; the default page ``report.html`` keeps the
    plain ``summary.md`` and ``summary.csv``."""
    if out.name == "report.html":
        return out.with_name("summary.md"), out.with_name("summary.csv")
    stem = out.stem if out.suffix else out.name
    return out.with_name(f"{stem}.summary.md"), out.with_name(f"{stem}.summary.csv")


def _written_by_report(path: Path, kind: str) -> bool:
    """Whether ``path`` is a page or summary a report wrote (pages of earlier versions,
    without the generator tag, are known by their style sheet)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    if kind == "page":
        return head.startswith("<!DOCTYPE html>") and (
            GENERATOR in head or CSS.strip().splitlines()[0] in head)
    lines = head.splitlines()
    if kind == "markdown":
        heads = "| " + " | ".join(SUMMARY_HEADS) + " |"
        return len(lines) > 2 and lines[0].startswith("# ") and lines[2] == heads
    # The columns of every summary, then those of the sweep's other metrics.
    head = summary_csv(SweepData(Path(), "", "", "", ()), []).splitlines()[0]
    return bool(lines) and (lines[0] == head or lines[0].startswith(head + ","))


def _run_or_sweep(folder: Path) -> tuple[str, Path] | None:
    """The nearest run directory or sweep folder holding ``folder`` (itself included)."""
    for here in (folder, *folder.parents):
        store = RunStore(here)
        # A config.toml alone may be anyone's: a run's starts with the run header.
        if store.history.exists() or store.checkpoint.exists() or store.is_run():
            return "run", here
        if (here / "sweep.json").is_file():
            return "sweep", here
    return None


def _sweep_runs(sweep: Path) -> set[str]:
    """The run folders sweep.json names (nothing where it cannot be read)."""
    try:
        meta = json.loads((sweep / "sweep.json").read_text())
        return {str(c["run"]) for c in meta["cells"] if isinstance(c, dict) and "run" in c}
    except (OSError, ValueError, TypeError, KeyError):
        return set()


def check_target(target: Target, force: bool) -> Path:
    """Where ``target`` may be written (symbolic links followed), or a one-line UserError:
    never over a file that a run or sweep owns, never onto something other than a regular
    file, and over a file no report wrote only with ``force``."""
    path = Path(os.path.realpath(target.path))
    try:
        mode: int | None = path.stat().st_mode
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        kind = next((k for test, k in FILE_KINDS if test(mode)), "not a regular file")
        raise UserError(f"{target.what}: is {kind}, not a regular file; give a file name")
    ours = mode is not None and _written_by_report(path, target.kind)
    owner = _run_or_sweep(path.parent)
    if owner is not None and not ours:
        kind, folder = owner
        name = path.name
        owned = (name.startswith(".") or mode is not None or (
            name in OWNED if kind == "run" else
            name in SWEEP_OWNED or name in _sweep_runs(folder)
            or (name.startswith("fitness-vs-") and name.endswith(".png"))))
        if owned:
            raise UserError(f"{target.what}: belongs to the {kind} {folder}; a report never "
                            f"writes over a {kind}'s files (give another --out)")
    if mode is not None and not ours and not force:
        raise UserError(f"{target.what}: exists and is not a report evobots wrote; "
                        "--force replaces it")
    return path


def write_whole(path: Path, text: str) -> None:
    """Replace ``path`` whole (a temporary file renamed over it): a reader sees the old file
    or the new one, and a hard link to the old one keeps the old contents."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
