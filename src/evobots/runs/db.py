"""The sweep results database: every run of a sweep, its status, generations and champion.

One database may hold many sweeps (a team's PostgreSQL); by default each sweep directory
has its own SQLite ``results.db``. Any SQLAlchemy URL works (``sqlite:///path``,
``postgresql+psycopg://user@host/db``; ``postgresql://`` means psycopg 3). The schema is
SQLAlchemy Core tables with Alembic revisions (runs/db_schema.py), documented in
docs/results.md; the driver opening a database brings it to this evobots's revision.

One writer: only the sweep driver writes, never an evaluation worker. After each run it reads
the run directory (history.csv, best.json) and writes the run's status, generations and
champion in one transaction. SQLite runs in WAL mode with a busy timeout and the driver's
transactions take the write lock up front (``BEGIN IMMEDIATE``), so ``evobots sweep
--status`` from another process and any number of readers never meet "database is locked".

Heartbeats follow Optuna's RDB storage: while a run executes, the driver stamps its row
every :data:`HEARTBEAT_SECONDS` with the database's own clock (drivers on several machines
share one clock that way), and a ``running`` row whose heartbeat is older than
:data:`STALE_SECONDS` belongs to a driver that died. ``--status`` shows it as ``stale``,
and the next ``evobots sweep`` takes it over with a compare-and-set (only a row still
stale, or not running, is claimed) and resumes it from its checkpoint.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection, Engine

from ..errors import UserError
from .db_schema import (  # the tables and versions, also read from here
    ADDED_COLUMNS,  # noqa: F401
    HEAD,  # noqa: F401
    champions,
    check_revision,
    create_wal_database,
    generations,
    metadata,  # noqa: F401
    migrate,
    runs,
    sweeps,
)
from .db_status import (  # --status's rows and table, also read from here
    SHOWN,  # noqa: F401
    CellStatus,  # noqa: F401
    RunState,
    SweepStatus,
    format_status,  # noqa: F401
    shown_status,  # noqa: F401
    sweep_status,
)
from .store import HISTORY_COLUMNS
from .summary import RunSummary

#: Seconds between two heartbeats of a running run.
HEARTBEAT_SECONDS = 10.0
#: A running run whose heartbeat is older than this is stale: its driver is gone. (Optuna's
#: grace period is two intervals; three leave room for a driver busy writing a big run.)
STALE_SECONDS = 3 * HEARTBEAT_SECONDS
#: The statuses of a run row.
STATUSES = ("pending", "running", "finished", "failed")
#: The name of the default database in a sweep directory.
DEFAULT_NAME = "results.db"


# ---------------------------------------------------------------------------- URLs
def database_url(db: str | None, out: Path) -> str:
    """The SQLAlchemy URL of ``--db`` (default: ``OUT/results.db``); ``postgresql://`` and
    ``postgres://`` mean psycopg 3."""
    if not db:
        return f"sqlite:///{(Path(out) / DEFAULT_NAME).resolve()}"
    try:
        url = sa.make_url(db)
    except sa.exc.ArgumentError:
        raise UserError(f"--db {db}: not a database URL (sqlite:///PATH or "
                        "postgresql://USER@HOST/DB)") from None
    if url.drivername in ("postgresql", "postgres"):
        url = url.set(drivername="postgresql+psycopg")
    if url.get_backend_name() == "sqlite" and (url.database in (None, "", ":memory:")
                                               or url.query.get("mode") == "memory"):
        raise UserError(f"--db {shown_url(db)}: an in-memory database is gone when the sweep "
                        "ends; give a file (sqlite:///PATH) or a server")
    return url.render_as_string(hide_password=False)


def shown_url(url: str) -> str:
    """The URL for messages: its password hidden."""
    try:
        return sa.make_url(url).render_as_string(hide_password=True)
    except sa.exc.ArgumentError:
        return "(not a database URL)"


def _db_error(origin: str, e: Exception) -> UserError:
    first = (str(getattr(e, "orig", None) or e).strip().splitlines() or [type(e).__name__])[0]
    return UserError(f"{origin}: {first}")


# ---------------------------------------------------------------------------- rows
def _number(v: Any) -> float | None:
    """A finite float, or None (best.json writes inf and nan as strings)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _int(v: Any) -> int | None:
    f = _number(v)
    return None if f is None else int(f)


def _cell_json(v: Any) -> str:
    return json.dumps(v, sort_keys=True)


# ---------------------------------------------------------------------------- the database
class ResultsDB:
    """A results database (SQLAlchemy Core). ``writer=True`` (the sweep driver) creates the
    tables, switches SQLite to WAL and takes SQLite's write lock at the start of each
    transaction; readers only read."""

    def __init__(self, url: str, *, writer: bool = False, origin: str | None = None) -> None:
        self.url = url
        self.writer = writer
        #: How messages name the database: the --db given, or the default file's path.
        self.origin = origin or f"--db {shown_url(url)}"
        backend = sa.make_url(url).get_backend_name()
        self.sqlite = backend == "sqlite"
        try:
            self.engine = self._engine()
            with self.engine.begin() as conn:
                # The writer migrates in a transaction holding the write lock; a reader
                # only refuses a database of a newer evobots.
                if writer:
                    migrate(conn, self.origin)
                else:
                    check_revision(conn, self.origin)
        except sa.exc.SQLAlchemyError as e:
            raise _db_error(self.origin, e) from None
        except ModuleNotFoundError as e:
            fix = ("`pip install 'evobots[postgres]'`" if backend == "postgresql" else
                   "install it with pip, or use sqlite:///PATH or postgresql://")
            raise UserError(f"{self.origin}: its driver is not installed ({e.name}); "
                            f"{fix}") from None

    def _engine(self) -> Engine:
        if not self.sqlite:
            return sa.create_engine(self.url, pool_pre_ping=True)
        path = sa.make_url(self.url).database
        if path and path != ":memory:" and not Path(path).exists():
            if not self.writer:
                raise UserError(f"{path}: no results database (has the sweep started?)")
            create_wal_database(Path(path), self.origin)
        engine = sa.create_engine(self.url, connect_args={"timeout": 30.0})
        begin = "BEGIN IMMEDIATE" if self.writer else "BEGIN"

        @sa.event.listens_for(engine, "connect")
        def _connect(dbapi: Any, record: Any) -> None:
            # pysqlite's own transaction handling is off: the "begin" hook below decides.
            dbapi.isolation_level = None
            cur = dbapi.cursor()
            cur.execute("PRAGMA busy_timeout = 30000")
            cur.execute("PRAGMA foreign_keys = ON")
            if self.writer:
                cur.execute("PRAGMA journal_mode = WAL")
                cur.execute("PRAGMA synchronous = NORMAL")
            cur.close()

        @sa.event.listens_for(engine, "begin")
        def _begin(conn: Connection) -> None:
            # A writer that began deferred and read first could not upgrade to the write
            # lock while another connection writes (SQLITE_BUSY without waiting); taking it
            # up front makes the busy timeout apply.
            conn.exec_driver_sql(begin)

        return engine

    @contextmanager
    def begin(self) -> Iterator[Connection]:
        """A transaction; database errors become one line naming the URL."""
        try:
            with self.engine.begin() as conn:
                yield conn
        except sa.exc.SQLAlchemyError as e:
            raise _db_error(self.origin, e) from None

    def close(self) -> None:
        self.engine.dispose()

    def now(self, conn: Connection) -> float:
        """The database's clock (unix seconds): heartbeats of drivers on other machines are
        compared on it, as Optuna does."""
        name = self.engine.dialect.name
        if name == "sqlite":
            q = "SELECT (julianday('now') - 2440587.5) * 86400.0"
        elif name == "postgresql":
            q = "SELECT extract(epoch from clock_timestamp())"
        else:
            return time.time()
        return float(conn.exec_driver_sql(q).scalar_one())

    # ------------------------------------------------------------------ sweeps
    def ensure_sweep(self, uuid: str, *, name: str, description: str, source: str,
                     spec: str, base: str, metrics: Sequence[str], out: Path) -> int:
        """The id of the sweep ``uuid``, its row made or brought up to date."""
        values = {"name": name, "description": description, "source": source, "spec": spec,
                  "base": base, "metrics": json.dumps(list(metrics)),
                  "out": str(Path(out).resolve()), "host": socket.gethostname()}
        with self.begin() as conn:
            now = self.now(conn)
            found = conn.execute(sa.select(sweeps.c.id).where(sweeps.c.uuid == uuid)).scalar()
            if found is not None:
                conn.execute(sweeps.update().where(sweeps.c.id == found)
                             .values(**values, updated=now))
                return int(found)
            key = conn.execute(sweeps.insert().values(
                uuid=uuid, created=now, updated=now, **values)).inserted_primary_key
            assert key is not None
            return int(key[0])

    def sweep_id(self, uuid: str) -> int | None:
        with self.begin() as conn:
            found = conn.execute(sa.select(sweeps.c.id).where(sweeps.c.uuid == uuid)).scalar()
        return None if found is None else int(found)

    # ------------------------------------------------------------------ runs
    def ensure_runs(self, sweep_id: int, cells: Iterable[Any],
                    hashes: dict[str, str] | None = None) -> dict[str, int]:
        """Rows for the cells (``pending`` when new); returns ``{run name: run id}``.
        ``hashes``: each run's config sha256, kept in its row (the sweep checked, before,
        that every run it keeps was made with that config)."""
        hashes = hashes or {}
        cells = list(cells)
        with self.begin() as conn:
            have = {str(k): (int(i), h) for k, i, h in conn.execute(
                sa.select(runs.c.name, runs.c.id, runs.c.config_sha256)
                .where(runs.c.sweep_id == sweep_id)).all()}
            new = [{"sweep_id": sweep_id, "name": c.name, "cell": c.cell_label,
                    "params": _cell_json(c.overrides), "labels": _cell_json(c.labels),
                    "seed": c.seed, "status": "pending",
                    "config_sha256": hashes.get(c.name)} for c in cells if c.name not in have]
            changed = [{"key": have[c.name][0], "cell": c.cell_label,
                        "params": _cell_json(c.overrides), "labels": _cell_json(c.labels),
                        "config_sha256": hashes[c.name]}
                       for c in cells if c.name in have and c.name in hashes
                       and have[c.name][1] != hashes[c.name]]
            if new:
                conn.execute(runs.insert(), new)
            if changed:
                conn.execute(runs.update().where(runs.c.id == sa.bindparam("key"))
                             .values(cell=sa.bindparam("cell"), params=sa.bindparam("params"),
                                     labels=sa.bindparam("labels"),
                                     config_sha256=sa.bindparam("config_sha256")), changed)
            ids = dict(conn.execute(sa.select(runs.c.name, runs.c.id)
                                    .where(runs.c.sweep_id == sweep_id)).all())
        return {str(k): int(v) for k, v in ids.items()}

    def states(self, sweep_id: int) -> list[RunState]:
        """Every run of the sweep, in the order they were added."""
        cols = [runs.c.id, runs.c.name, runs.c.cell, runs.c.seed, runs.c.status,
                runs.c.error, runs.c.heartbeat, runs.c.host, runs.c.best_fitness]
        if self._has_pid():
            cols.append(runs.c.pid)
        with self.begin() as conn:
            rows = conn.execute(sa.select(*cols).where(runs.c.sweep_id == sweep_id)
                                .order_by(runs.c.id)).all()
        return [RunState(*r) for r in rows]

    def _has_pid(self) -> bool:
        """Whether ``runs`` has the pid column (a reader of an older database may not)."""
        if not hasattr(self, "_pid_column"):
            try:
                names = {c["name"] for c in sa.inspect(self.engine).get_columns("runs")}
            except sa.exc.SQLAlchemyError as e:
                raise _db_error(self.origin, e) from None
            self._pid_column = "pid" in names
        return self._pid_column

    def stale_before(self, conn: Connection, stale_after: float = STALE_SECONDS) -> float:
        return self.now(conn) - stale_after

    def claim(self, run_id: int, host: str, stale_after: float = STALE_SECONDS, *,
              pid: int | None = None, orphan_of: int | None = None,
              finished: bool = False) -> bool:
        """Mark a run running for this driver (process ``pid``), unless another live driver
        has it, or has finished it since this driver listed its runs: the compare-and-set
        takes only a row that is pending or failed, or running with a stale heartbeat or
        (``orphan_of``) held by a process of this host now gone; a finished row only with
        ``finished`` (its folder, which the caller checked, says the run is unfinished)."""
        with self.begin() as conn:
            now = self.now(conn)
            held = [runs.c.heartbeat.is_(None), runs.c.heartbeat < now - stale_after]
            if orphan_of is not None:
                held.append(sa.and_(runs.c.host == host, runs.c.pid == orphan_of))
            taken = ["running"] if finished else ["running", "finished"]
            free = [runs.c.status.notin_(taken),
                    sa.and_(runs.c.status == "running", sa.or_(*held))]
            values: dict[str, Any] = {"status": "running", "heartbeat": now, "host": host,
                                      "error": None, "started": time.time(), "finished": None}
            if pid is not None:
                values["pid"] = pid
            done = conn.execute(runs.update().where(runs.c.id == run_id)
                                .where(sa.or_(*free)).values(**values))
            return bool(done.rowcount)

    def beat(self, run_ids: Sequence[int]) -> None:
        """Stamp the heartbeat of these running runs."""
        self._update_running(run_ids, lambda conn: {"heartbeat": self.now(conn)})

    def release(self, run_ids: Sequence[int]) -> None:
        """Runs this driver claimed but never finished (it was stopped): pending again, so
        that --status tells them apart from runs still executing."""
        self._update_running(run_ids, lambda conn: {"status": "pending", "heartbeat": None})

    def _update_running(self, run_ids: Sequence[int],
                        values: Callable[[Connection], dict[str, Any]]) -> None:
        """Set ``values(conn)`` on those of ``run_ids`` that are still running."""
        if not run_ids:
            return
        with self.begin() as conn:
            conn.execute(runs.update()
                         .where(runs.c.id.in_(list(run_ids)))
                         .where(runs.c.status == "running")
                         .values(**values(conn)))

    def record(self, run_id: int, *, status: str, error: str | None, host: str | None,
               started: float | None, finished: float | None, data: RunSummary) -> None:
        """A run's outcome and what its directory holds (generations, champion), in one
        transaction."""
        if status not in STATUSES:
            raise ValueError(f"status {status!r}")
        best = data.best or {}
        last = data.history[-1] if data.history else {}
        values = {
            "status": status, "error": error, "host": host, "started": started,
            "finished": finished, "heartbeat": None, "note": data.note,
            "best_fitness": _number(best.get("fitness", max(
                (r["best"] for r in data.history), default=None))),
            "evaluations": _int(best.get("evaluations", last.get("evaluations"))),
            "generations": _int(best.get("generations", len(data.history))),
            "evaluations_to_success": _int(best.get("evaluations_to_success")),
            "wall_s": _number(best.get("wall_s", sum(r["wall_s"] for r in data.history))),
        }
        gens = [{"run_id": run_id, "generation": int(r["generation"]),
                 **{c: (int(r[c]) if c == "evaluations" else _number(r[c]))
                    for c in HISTORY_COLUMNS if c != "generation"}}
                for r in data.history]
        with self.begin() as conn:
            conn.execute(runs.update().where(runs.c.id == run_id).values(**values))
            conn.execute(generations.delete().where(generations.c.run_id == run_id))
            if gens:
                conn.execute(generations.insert(), gens)
            conn.execute(champions.delete().where(champions.c.run_id == run_id))
            if data.best is not None:
                info = best.get("info") or {}
                conn.execute(champions.insert().values(
                    run_id=run_id, genome=json.dumps(best.get("genome")),
                    fitness=_number(best.get("fitness")),
                    labels=json.dumps(list(info.get("labels") or [])),
                    generation=_int(best.get("generation"))))

    def status(self, sweep_id: int, stale_after: float = STALE_SECONDS,
               only: Sequence[str] | None = None) -> SweepStatus:
        """Counts per cell and the failed runs' errors. ``only``: the runs of the sweep as
        last run (its sweep.json); the database's other rows (an edited grid value, fewer
        --seeds since) are counted apart, as table.md and reports leave them out too."""
        states = self.states(sweep_id)
        with self.begin() as conn:
            cutoff = self.stale_before(conn, stale_after)
        left_out: list[str] = []
        if only is not None:
            keep = set(only)
            left_out = [s.name for s in states if s.name not in keep]
            states = [s for s in states if s.name in keep]
        status = sweep_status(states, cutoff)
        status.left_out = left_out
        return status


# ---------------------------------------------------------------------------- heartbeats
class Heartbeat:
    """A driver thread stamping the heartbeat of every run it holds, however many the
    executor runs at once; a failed beat is said once and retried, never fatal."""

    def __init__(self, db: ResultsDB, interval: float | None = None,
                 warn: Any = None) -> None:
        self.db = db
        self.interval = HEARTBEAT_SECONDS if interval is None else interval
        self._ids: set[int] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._warn = warn
        self._warned = False
        self._thread = threading.Thread(target=self._loop, name="evobots-heartbeat",
                                        daemon=True)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def add(self, run_id: int) -> None:
        with self._lock:
            self._ids.add(run_id)

    def discard(self, run_id: int) -> None:
        with self._lock:
            self._ids.discard(run_id)

    def held(self) -> list[int]:
        with self._lock:
            return sorted(self._ids)

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.db.beat(self.held())
            except Exception as e:  # noqa: BLE001 - a missed beat must not stop a sweep
                if self._warn and not self._warned:
                    self._warn(f"heartbeat failed ({e}); retrying")
                    self._warned = True
