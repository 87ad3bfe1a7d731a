"""The run directory on disk: config, history, per-individual fitness log, checkpoint, best.

Crash safety: each generation first appends to ``history.csv`` and ``fitness.f64``, then
atomically replaces ``checkpoint`` (temp file + ``os.replace``). The checkpoint records how
many rows and values the appended files should hold, so resuming after a kill at any moment
truncates them back to the last checkpoint and goes on from there. Files shorter than the
checkpoint, or that disagree with it, are damage: resuming refuses them rather than fill the
gap (:meth:`RunStore.check_appends`).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import pickle
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..errors import UserError
from . import statedata

HISTORY_COLUMNS = [
    "generation",
    "evaluations",
    "best",
    "mean",
    "min",
    "std",
    "diversity",
    "best_ever",
    "wall_s",
]
#: Columns that measure time and so differ between otherwise identical runs.
WALL_COLUMNS = {"wall_s"}
#: Format 4: data (JSON and arrays, see statedata.py); 3 and before were pickles.
CHECKPOINT_FORMAT = 4
LEGACY_FORMATS = (3,)
#: The names a run directory owns: the store's files, the environments' outputs and the
#: default outputs of the commands that read a run (`replay`, `export`, `export-model`).
#: ``run --force`` removes exactly these (and their temp files); anything else is the user's.
OWNED = (
    "config.toml", "history.csv", "fitness.f64", "checkpoint", "best.json", "fitness.png",
    "path.png", "path.gif", "best.lasm",
    "robot.json", "replay.npz", "champion.png", "champion.mp4", "champion.gif",
    "cgp.svg", "cgp.png", "controller.c", "controller.py",
    "replay.mp4", "replay.gif", "champion.xml", "champion.urdf", "dna.csv", "best.dna-csv",
    "crosscheck.json", "archive.npz", "archive.png", "adapt.json", "adapt.png",
    "recovered.npz", "recovered.png", "recovered.mp4",
)
#: The first line of a run's config.toml (see :func:`evobots.config.run_config_header`).
RUN_CONFIG_HEADER = "# evobots run config"


def compress_sizes(sizes: list[int]) -> list[list[int]]:
    """Generation sizes as runs ``[[size, count], ...]``: a checkpoint stays small however
    long the run (an optimizer asks the same number almost every generation)."""
    out: list[list[int]] = []
    for s in sizes:
        if out and out[-1][0] == s:
            out[-1][1] += 1
        else:
            out.append([int(s), 1])
    return out


def expand_sizes(runs: list[list[int]]) -> list[int]:
    return [size for size, count in runs for _ in range(count)]


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never half."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, text.encode())


class HistoryError(UserError):
    """A damaged history.csv; ``line`` is the first bad line (1 is the header)."""

    def __init__(self, message: str, line: int) -> None:
        super().__init__(message)
        self.line = line


def cell_text(v: float) -> str:
    return str(int(v)) if v.is_integer() else repr(v)


def fitness_value(v: Any) -> float:
    """best.json's fitness as a float: a number, or the text JSON keeps non-finite values
    as ("inf", "-inf", "nan"); anything else is NaN."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    if v in ("inf", "-inf", "nan"):
        return float(v)
    return float("nan")


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return repr(float(v))
    return str(v)


@dataclass
class RunStore:
    """Paths and file operations of one run directory. ``extra_columns``: the history
    columns the run's optimizer adds after :data:`HISTORY_COLUMNS` (a map's coverage), as
    :meth:`start_files` wrote them or :meth:`read_history` read them from the header."""

    root: Path
    extra_columns: tuple[str, ...] = ()

    @property
    def columns(self) -> list[str]:
        return [*HISTORY_COLUMNS, *self.extra_columns]

    @property
    def config(self) -> Path:
        return self.root / "config.toml"

    @property
    def history(self) -> Path:
        return self.root / "history.csv"

    @property
    def fitness_log(self) -> Path:
        return self.root / "fitness.f64"

    @property
    def checkpoint(self) -> Path:
        return self.root / "checkpoint"

    @property
    def best(self) -> Path:
        return self.root / "best.json"

    @property
    def fitness_png(self) -> Path:
        return self.root / "fitness.png"

    def exists(self) -> bool:
        return self.checkpoint.exists() or self.config.exists()

    def is_run(self) -> bool:
        """True when config.toml is one evobots wrote (it starts with the run header): only
        then is the folder a run that ``run --force`` may start over."""
        try:
            with open(self.config, "rb") as f:
                return f.read(len(RUN_CONFIG_HEADER)) == RUN_CONFIG_HEADER.encode()
        except OSError:
            return False

    def foreign_entries(self) -> list[str]:
        """What the folder holds besides the lock file (sorted names; [] when it is new)."""
        try:
            return sorted(p.name for p in self.root.iterdir() if p.name != ".lock")
        except (FileNotFoundError, NotADirectoryError):
            return []

    def clear(self) -> None:
        """Remove every file the run directory owns (:data:`OWNED`), for ``run --force``;
        other files stay."""
        for name in OWNED:
            for path in (self.root / name, self.root / f".{name}.tmp"):
                if path.is_file() or path.is_symlink():
                    path.unlink()
        # A map's gallery (elites/elite-N.npz, .png, .mp4, .gif), and its folder if empty.
        gallery = self.root / "elites"
        if gallery.is_dir() and not gallery.is_symlink():
            for path in gallery.glob("elite-*"):
                if path.suffix in (".npz", ".png", ".mp4", ".gif") and path.is_file():
                    path.unlink()
            with contextlib.suppress(OSError):
                gallery.rmdir()

    def damaged(self, what: str) -> UserError:
        """The one-line refusal of a damaged run directory."""
        return UserError(f"{what}; the run directory is damaged: restore the file, or start "
                         f"over with `evobots run {self.config} --out {self.root} --force`")

    def lock(self) -> Any:
        """Claim the run for this process until it exits: a second writer (a `resume` while
        the run goes on, a `run --force` into it) would interleave appends and corrupt it.

        Returns the open lock file, which holds the lock while it stays open. Where
        ``fcntl`` does not exist (Windows) runs are not locked.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return None
        try:
            f = open(self.root / ".lock", "a+")  # kept open: it holds the lock
        except OSError as e:
            raise UserError(f"{self.root / '.lock'}: cannot open the run's lock file "
                            f"({e.strerror})") from None
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            pid = f.read().strip()
            f.close()
            who = f" (pid {pid})" if pid else ""
            raise UserError(f"{self.root}: another evobots process{who} is writing this run; "
                            "wait for it to finish or stop it first") from None
        try:
            same = os.fstat(f.fileno()).st_ino == os.stat(self.root / ".lock").st_ino
        except OSError:
            same = False
        if not same:
            # The holder removed the file (its run ended) between our open and our lock:
            # this lock guards nothing, so take the run's new lock file instead.
            f.close()
            return self.lock()
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        return f

    def unlock(self, lock: Any) -> None:
        """Let go of a lock from :meth:`lock`: the lock file is removed while still held
        (so a finished run leaves no ``.lock`` with a stale process id behind), then
        closed."""
        if lock is None:
            return
        with contextlib.suppress(OSError):
            (self.root / ".lock").unlink()
        lock.close()

    # ---------------------------------------------------------------- appends
    def start_files(self, extra_columns: tuple[str, ...] = ()) -> bytes:
        """Empty logs; returns history.csv's first bytes (its header line)."""
        self.root.mkdir(parents=True, exist_ok=True)
        self.extra_columns = tuple(extra_columns)
        header = (",".join(self.columns) + "\n").encode()
        atomic_write(self.history, header)
        atomic_write(self.fitness_log, b"")
        return header

    def append_generation(self, row: dict[str, Any], fitness: np.ndarray) -> bytes:
        """Append one generation to the logs; returns the bytes added to history.csv."""
        line = (",".join(_fmt(row[c]) for c in self.columns) + "\n").encode()
        with open(self.fitness_log, "ab") as f:
            f.write(np.asarray(fitness, dtype="<f8").tobytes())
        with open(self.history, "ab") as f:
            f.write(line)
        return line

    def check_appends(self, history_bytes: int, history_sha256: str, n_rows: int,
                      n_values: int) -> None:
        """Refuse (a UserError) append-only files that hold less than the checkpoint
        records, or other generations than it (checked against the sha256 of history.csv's
        first ``history_bytes`` bytes). More than it records is what a kill between the
        appends and the checkpoint leaves: :meth:`restore_appends` cuts that back."""
        try:
            size = self.fitness_log.stat().st_size
        except FileNotFoundError:
            raise self.damaged(f"{self.fitness_log}: missing") from None
        if size < n_values * 8:
            raise self.damaged(f"{self.fitness_log}: holds {size // 8} of the {n_values} "
                               "fitness values the checkpoint records")
        try:
            data = self.history.read_bytes()
        except FileNotFoundError:
            raise self.damaged(f"{self.history}: missing") from None
        have = data[: data.rfind(b"\n") + 1].count(b"\n") - 1  # complete lines only
        if have < n_rows:
            raise self.damaged(f"{self.history}: holds {max(have, 0)} of the {n_rows} "
                               "generations the checkpoint records")
        if (len(data) < history_bytes
                or hashlib.sha256(data[:history_bytes]).hexdigest() != history_sha256):
            raise self.damaged(f"{self.history}: its first {n_rows} generations are not the "
                               "ones the checkpoint records")

    def restore_appends(self, history_bytes: int, history_sha256: str, n_rows: int,
                        n_values: int) -> None:
        """Make history.csv and fitness.f64 match the checkpoint exactly, once
        :meth:`check_appends` has found nothing missing."""
        self.check_appends(history_bytes, history_sha256, n_rows, n_values)
        with open(self.history, "r+b") as f:
            f.truncate(history_bytes)
        with open(self.fitness_log, "r+b") as f:
            f.truncate(n_values * 8)

    def history_generations(self) -> int:
        """How many complete generation lines history.csv holds, valid or not (0 when it
        is missing): what a run without a checkpoint would lose by starting over."""
        try:
            data = self.history.read_bytes()
        except OSError:
            return 0
        return max(data.count(b"\n") - 1, 0)

    # ---------------------------------------------------------------- checkpoint
    def save_checkpoint(self, state: dict[str, Any]) -> None:
        """Write the checkpoint as data (:mod:`evobots.runs.statedata`: JSON and arrays in
        one zip), replacing the old one atomically."""
        atomic_write(self.checkpoint, statedata.encode({"format": CHECKPOINT_FORMAT, **state}))

    def is_legacy_checkpoint(self) -> bool:
        """True when the checkpoint is a pickle written by an earlier evobots (format 3 or
        before), which only ``load_checkpoint(trust=True)`` reads."""
        try:
            with open(self.checkpoint, "rb") as f:
                head = f.read(2)
        except OSError:
            return False
        # Pickle protocols 2 to 5 start with the PROTO opcode, 0x80, then the protocol.
        return len(head) == 2 and head[0] == 0x80 and 2 <= head[1] <= 5

    def legacy_refusal(self, hint: str | None = None) -> UserError:
        """The one-line refusal of a pickled checkpoint; ``hint``: how to trust it."""
        how = hint or f"`evobots resume {self.root} --trust`"
        return UserError(f"{self.checkpoint}: a pickled checkpoint from an earlier evobots, "
                         f"which can run code when read; only if you trust where the run "
                         f"came from, {how} reads it once and rewrites it as data")

    def load_checkpoint(self, trust: bool = False,
                        hint: str | None = None) -> dict[str, Any] | None:
        """The checkpoint's state (None when there is none). It is data and never runs code;
        a pickle from an earlier evobots is refused in one line unless ``trust`` (then one
        line warns, and the next save writes it as data)."""
        try:
            data = self.checkpoint.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:
            raise UserError(f"{self.checkpoint}: cannot read ({e.strerror})") from None
        if self.is_legacy_checkpoint():
            if not trust:
                raise self.legacy_refusal(hint)
            print(f"evobots: warning: {self.checkpoint}: reading a pickled checkpoint from an "
                  "earlier evobots (trusted); it is rewritten as data", file=sys.stderr)
            try:
                state = pickle.loads(data)  # trusted by the user, explicitly (--trust)
            except Exception as e:  # a checkpoint is always written whole; this is corruption
                raise UserError(f"{self.checkpoint}: unreadable checkpoint ({e})") from None
            if not isinstance(state, dict) or state.get("format") not in LEGACY_FORMATS:
                raise UserError(f"{self.checkpoint}: not an evobots checkpoint")
            return state
        try:
            state = statedata.decode(data)
        except statedata.StateDataError as e:
            raise UserError(f"{self.checkpoint}: unreadable checkpoint ({e})") from None
        if state.get("format") != CHECKPOINT_FORMAT:
            raise UserError(f"{self.checkpoint}: checkpoint format {state.get('format')} "
                            f"is not {CHECKPOINT_FORMAT}")
        return state

    # ---------------------------------------------------------------- reading
    def read_history(self) -> list[dict[str, float]]:
        """history.csv's rows as numbers; a damaged file is a :class:`HistoryError` naming
        its line. A last line without its newline is a generation still being written (or
        cut by a kill) and is left out, unless best.json says the run has finished."""
        if not self.root.is_dir():
            what = ("is a file, not a run directory" if self.root.exists()
                    else "no such run directory")
            raise UserError(f"{self.root}: {what}")
        try:
            data = self.history.read_bytes()
        except FileNotFoundError:
            raise UserError(f"{self.root}: not a run directory (no history.csv)") from None
        except OSError as e:
            raise UserError(f"{self.history}: cannot read ({e.strerror})") from None
        lines = data.split(b"\n")
        if lines[-1] and not self.best.exists():
            lines[-1] = b""
        if lines[-1]:
            self._bad_history(len(lines), "cut short (no newline at the end)")
        lines.pop()
        base = ",".join(HISTORY_COLUMNS).encode()
        head = lines[0].rstrip(b"\r") if lines else b""
        if head != base and not head.startswith(base + b","):
            self._bad_history(1, "not the history header")
        extra = head[len(base) + 1:].decode("ascii", "replace").split(",") if head != base else []
        if any(not c.replace("_", "").isalnum() for c in extra):
            self._bad_history(1, "not the history header")
        self.extra_columns = tuple(extra)
        columns = self.columns
        rows = []
        for n, raw in enumerate(lines[1:], start=2):
            try:
                text = raw.rstrip(b"\r").decode("ascii")
            except UnicodeDecodeError:
                self._bad_history(n, "not text")
            cells = text.split(",")
            if len(cells) != len(columns):
                self._bad_history(n, f"{len(cells)} values, not {len(columns)}")
            row = {}
            for key, cell in zip(columns, cells, strict=True):
                try:
                    row[key] = float(cell)
                except ValueError:
                    self._bad_history(n, f"{key} {cell[:20]!r} is not a number")
            if row["generation"] != n - 2:
                self._bad_history(n, f"generation {cell_text(row['generation'])}, "
                                     f"expected {n - 2}")
            rows.append(row)
        return rows

    def _bad_history(self, line: int, problem: str) -> NoReturn:
        raise HistoryError(f"{self.history}: line {line}: {problem}; the file is damaged",
                           line)

    def individuals(self) -> list[np.ndarray]:
        """Fitness of every individual, one array per generation (sizes from the
        checkpoint; empty before the first generation)."""
        state = self.load_checkpoint()
        return self.read_fitness_log(expand_sizes(state["sizes"]) if state else [])

    def config_data(self) -> dict[str, Any]:
        """The raw keys of config.toml, or {} when it is missing or unreadable (for tables
        that must go on past a damaged run; :func:`evobots.config.load_run_config`
        validates)."""
        import tomllib

        try:
            return tomllib.loads(self.config.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            return {}

    def read_fitness_log(self, sizes: list[int]) -> list[np.ndarray]:
        data = np.fromfile(self.fitness_log, dtype="<f8") if self.fitness_log.exists() else None
        if data is None:
            return []
        out, pos = [], 0
        for n in sizes:
            out.append(data[pos : pos + n])
            pos += n
        return out

    def read_best(self) -> dict[str, Any]:
        if not self.best.exists():
            raise UserError(f"{self.root}: no best.json yet (has the run finished a generation?)")
        try:
            data = json.loads(self.best.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise UserError(f"{self.best}: unreadable ({e}); `evobots resume {self.root}` "
                            "writes it again") from None
        if not isinstance(data, dict):
            raise UserError(f"{self.best}: not a champion record; `evobots resume {self.root}` "
                            "writes it again")
        return data

    @property
    def archive(self) -> Path:
        return self.root / "archive.npz"

    def write_archive(self, arrays: dict[str, np.ndarray]) -> Path:
        """``archive.npz``: a map of elites as plain arrays (no object arrays: it is read
        back with ``allow_pickle=False``)."""
        buf = io.BytesIO()
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        atomic_write(self.archive, buf.getvalue())
        return self.archive

    def read_archive(self) -> dict[str, np.ndarray]:
        """What :meth:`write_archive` wrote; a one-line error when the run has no map."""
        try:
            with np.load(self.archive, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise UserError(f"{self.root}: no archive.npz (a run of a quality-diversity "
                            "optimizer, map-elites or cma-me, writes one)") from None
        except (OSError, ValueError, zipfile.BadZipFile) as e:
            raise UserError(f"{self.archive}: not an archive of elites ({e})") from None

    def write_best(self, data: dict[str, Any]) -> None:
        atomic_write_text(self.best, json.dumps(data, indent=2) + "\n")
