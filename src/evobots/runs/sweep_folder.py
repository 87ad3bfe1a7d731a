"""The sweep folder: its records (sweep.json, sweep-id.json and the database they name) and
the checks made before a sweep writes into it.

``OUT`` belongs to one sweep (``sweep.json`` names it), and is never a run directory or,
without ``force``, a folder of other files (:func:`check_out`). A run the sweep keeps
(finished, or checkpointed) must have been made with the config the sweep now gives it,
else the sweep is refused in one line naming the run and its first changed key
(:func:`check_runs`). ``sweep-id.json`` keeps the sweep's key in its results database and
the ``--db`` it last used, which :func:`sweep_database` finds again for ``--status`` and
reports.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import build_config
from ..errors import UserError
from .store import RunStore, atomic_write_text
from .sweep_spec import SWEEP_FILES, Cell, Overrides, Sweep

#: The sweep's identity in a results database (see runs/db.py), kept in its folder.
SWEEP_ID_FILE = "sweep-id.json"


def sweep_record(sweep: Sweep, cells: list[Cell]) -> dict[str, Any]:
    """OUT/sweep.json: what the sweep is and which run is which cell, for reports."""
    return {
        "label": sweep.label,
        "description": sweep.spec.description,
        "source": sweep.source,
        "base": sweep.spec.base,
        "metrics": list(sweep.spec.metrics),
        "cells": [{"run": c.name, "cell": c.cell_label, "labels": c.labels,
                   "overrides": c.overrides, "seed": c.seed} for c in cells],
    }


def read_sweep_id(path: Path) -> dict[str, Any]:
    """sweep-id.json checked: ``{"id": str, "db": str or null}`` ({} when missing)."""
    record = read_record(path, "the sweep's key in its results database")
    for key in ("id", "db"):
        if record.get(key) is not None and not isinstance(record[key], str):
            raise UserError(f"{path}: {key} = {json.dumps(record[key])}: not a string; the "
                            "file records the sweep's key in its results database (remove "
                            "it to start a new record)")
    return record


def sweep_identity(out: Path, db: str | None = None) -> str:
    """The sweep's UUID, made on its first run and kept in OUT/sweep-id.json with the
    ``--db`` it last used (password hidden), so ``--status DIR`` finds both."""
    import uuid

    from .db import shown_url

    path = out / SWEEP_ID_FILE
    record = read_sweep_id(path)
    ident = str(record.get("id") or uuid.uuid4())
    shown = shown_url(db) if db else None
    if record.get("id") != ident or record.get("db") != shown:
        atomic_write_text(path, json.dumps({"id": ident, "db": shown}, indent=2) + "\n")
    return ident


def read_record(path: Path, what: str) -> dict[str, Any]:
    """A JSON object the sweep wrote (sweep.json, sweep-id.json); {} when it is missing,
    a one-line UserError when it is not an object."""
    try:
        data = json.loads(path.read_text())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        data = None
    if not isinstance(data, dict):
        raise UserError(f"{path}: unreadable or not a JSON object; it records {what} "
                        "(remove it to start a new record)")
    return data


def check_out(sweep: Sweep, out: Path, force: bool = False) -> None:
    """Refuse a folder the sweep must not write into, before anything is written: another
    sweep's folder, a run directory, or a folder of other files (unless ``force``)."""
    if not out.exists():
        return
    flag = f"--out {out}"
    if not out.is_dir():
        raise UserError(f"{flag}: is a file, not a folder")
    record = read_record(out / "sweep.json", "which sweep the folder holds")
    if record:
        label, base = record.get("label"), record.get("base")
        if label != sweep.label:
            raise UserError(f"{flag}: holds the sweep {label!r} (base {base!r}), not "
                            f"{sweep.label!r} (base {sweep.spec.base!r}); a sweep folder "
                            "holds one sweep: give another --out")
        return
    if (out / SWEEP_ID_FILE).exists():
        return  # started (its database record made) before sweep.json was written
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    listed = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
    if RunStore(out).is_run() or (out / "history.csv").exists():
        raise UserError(f"{flag}: is a run directory ({listed}); give a new or empty folder "
                        "for the sweep")
    if not force:
        raise UserError(f"{flag}: the folder holds files and no evobots sweep ({listed}); "
                        "give a new or empty folder, or --force to write the sweep's files "
                        "(table.md, table.csv, fitness.png...) among them")


def _comparable(data: dict[str, Any]) -> dict[str, Any]:
    from .config_record import UNRESULTED_KEYS

    return {k: v for k, v in data.items() if k not in UNRESULTED_KEYS}


def _shown(v: Any) -> str:
    from .config_record import shown_value

    return shown_value(v)


def config_change(run_dir: Path, config: Any) -> str | None:
    """None when the run in ``run_dir`` was made with ``config`` (everything that decides
    its results); else its first changed key, as "KEY is OLD there, the sweep now asks for
    NEW". A run's config.toml is compared as written first (cheap, and nothing of it is
    loaded); only when the text differs is it validated, so that a key added to evobots
    since (with its default) is no change."""
    from ..config import load_run_config, parse_toml, to_toml, validate
    from .config_record import config_record, first_change

    path = RunStore(run_dir).config
    want_text = to_toml(config)
    try:
        have_raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        return "config.toml is missing, so nothing says which config it ran"
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return "config.toml is unreadable, so nothing says which config it ran"
    want_raw = tomllib.loads(want_text)
    if _comparable(have_raw) == _comparable(want_raw):
        return None
    try:
        have, have_hash = config_record(load_run_config(path)[0])
        want, want_hash = config_record(validate(parse_toml(want_text, str(path)), str(path)))
    except UserError:
        have, want, have_hash, want_hash = (_comparable(have_raw), _comparable(want_raw),
                                            "", "-")
    if have_hash == want_hash:
        return None
    change = first_change(have, want)
    if change is None:
        return "its config differs"
    return (f"{change[0]} is {_shown(change[1])} there, the sweep now asks for "
            f"{_shown(change[2])}")


def check_runs(sweep: Sweep, out: Path, cells: list[Cell], configs: dict[str, Any],
               quick: bool) -> None:
    """Every run the sweep would skip (finished) or resume (checkpointed) must have been
    made with the config the sweep now gives it; else one line naming the run and its
    first changed key, before anything is written."""
    for c in cells:
        store = RunStore(out / c.name)
        if not (store.best.exists() or store.checkpoint.exists()):
            continue  # nothing kept: the run starts (over) with the config asked for
        if not store.best.exists() and not store.config.is_file():
            continue  # resuming refuses it, and the run is recorded failed with why
        change = config_change(out / c.name, configs[c.name][0])
        if change is None:
            continue
        hint = ""
        if sweep.spec.quick:
            other = build_config(sweep.spec.base, seed=c.seed,
                                 overrides=_quick_toggled(sweep, c, quick),
                                 overrides_from=f"{sweep.source}: run {c.name}")[0]
            if config_change(out / c.name, other) is None:
                hint = (" (it was made without --quick: drop --quick)" if quick
                        else " (it was made with --quick: add --quick)")
        raise UserError(f"{out / c.name}: {change}{hint}; a sweep reuses only runs of its "
                        "own config: undo the edit, or give another --out")


def _quick_toggled(sweep: Sweep, cell: Cell, quick: bool) -> Overrides:
    """The cell's overrides as the other --quick setting gives them."""
    if not quick:
        return cell.overrides | sweep.spec.quick
    plain = next(c for c in sweep.cells(max_runs=None) if c.name == cell.name)
    return plain.overrides


def new_folders(out: Path) -> list[Path]:
    """The folders ``out.mkdir(parents=True)`` would create, deepest first."""
    made: list[Path] = []
    p = out.absolute()
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    return made


def remove_new(made: list[Path]) -> None:
    """Undo :func:`new_folders` after an early error: the sweep's own files in them, then
    the folders, where nothing else was put there."""
    if not made:
        return
    if not made[0].is_dir():
        return
    for name in SWEEP_FILES:
        (made[0] / name).unlink(missing_ok=True)
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            return


@dataclass(frozen=True)
class SweepDatabase:
    """Where a sweep folder's results are: its key and the database it last wrote."""

    #: The sweep's UUID, its key in the database (sweep-id.json's ``id``).
    ident: str
    #: The SQLAlchemy URL: ``--db``, else the one sweep-id.json names, else OUT/results.db.
    url: str
    #: How messages name the database.
    origin: str
    #: Whether the URL was given or recorded, rather than the default file.
    named: bool


def sweep_database(folder: Path, db: str | None = None, flag: str = "--status") -> SweepDatabase:
    """The database of the sweep in ``folder``: ``db`` (a ``--db`` given), else the one its
    sweep-id.json names (without a password), else ``folder/results.db``; one-line errors
    (starting with ``flag``) for a folder that is not a sweep's."""
    from .db import database_url, shown_url

    where = folder / SWEEP_ID_FILE
    if not folder.is_dir():
        raise UserError(f"{flag} {folder}: no such sweep folder")
    if not where.exists():
        raise UserError(f"{flag} {folder}: not a sweep folder (no {SWEEP_ID_FILE}; has "
                        "the sweep started?)")
    record = read_sweep_id(where)
    if not record.get("id"):
        raise UserError(f"{where}: names no id; it records the sweep's key in its results "
                        "database")
    recorded = record.get("db")
    given = db
    if not db and recorded:
        if "***" in recorded:
            raise UserError(f"{flag} {folder}: the sweep writes to {recorded}; give "
                            "--db URL with its password")
        db = recorded
    url = database_url(db, folder)
    origin = f"--db {shown_url(url)}" if given else (
        f"{where}: db {shown_url(url)}" if db else str(folder / "results.db"))
    return SweepDatabase(str(record["id"]), url, origin, bool(db))
