"""The results database's making: its SQLite file, its tables (SQLAlchemy Core) and their
versions, Alembic migrations shipped in runs/migrations/ and applied when the sweep driver
opens a database.

A shared PostgreSQL database outlives an evobots version, so the schema has revisions, as
Optuna's RDB storage has: the driver upgrades a database to this evobots's head revision
in the transaction that holds the database's write lock (SQLite's ``BEGIN IMMEDIATE``, an
advisory lock on PostgreSQL), so two drivers never migrate at once. A database an earlier
evobots made (its tables, no ``alembic_version``) gets the columns added since the first
schema and is stamped as the first revision; one of a newer evobots (a revision this one
does not know) is refused in one line, by writers and readers alike.

:data:`metadata` is the schema as the code uses it; revision 0001 creates the same tables
(tests/test_results_db.py compares them).
"""

from __future__ import annotations

import threading
from functools import cache
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy import (
    BigInteger,
    Column,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    UniqueConstraint,
)
from sqlalchemy.engine import Connection

from ..errors import UserError
from .store import HISTORY_COLUMNS

#: The migration scripts (Alembic's script_location), inside the package.
MIGRATIONS = Path(__file__).resolve().parent / "migrations"
#: Every revision of the schema, oldest first; the last is the head this code writes.
#: (Readers check a database against it without loading Alembic; a test checks it against
#: the scripts.)
REVISIONS = ("0001",)
HEAD = REVISIONS[-1]
#: The revision a database of an evobots before versioning is stamped as.
INITIAL = REVISIONS[0]
#: Columns of ``runs`` added before versioning: a database that old gets them before it
#: is stamped as :data:`INITIAL`, whose ``runs`` has them.
ADDED_COLUMNS = {"config_sha256": "VARCHAR(64)", "pid": "INTEGER"}
#: Alembic's table of the revision a database is at.
VERSION_TABLE = "alembic_version"
#: The PostgreSQL advisory lock that makes migrations of one database take turns.
LOCK_KEY = 0x65766F626F7473  # "evobots"
#: Alembic's command context is one per process: two threads migrating two databases at
#: once would share it.
_ALEMBIC = threading.Lock()

metadata = MetaData()

sweeps = Table(
    "sweeps", metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    # The sweep's identity: kept in OUT/sweep-id.json, so one database holds many sweeps.
    Column("uuid", String(36), nullable=False, unique=True),
    Column("name", String(255), nullable=False),
    Column("description", Text, nullable=False),
    Column("source", Text, nullable=False),
    Column("spec", Text, nullable=False),
    Column("base", Text, nullable=False),
    Column("metrics", Text, nullable=False),
    Column("out", Text, nullable=False),
    Column("host", String(255), nullable=False),
    Column("created", Float, nullable=False),
    Column("updated", Float, nullable=False),
)

runs = Table(
    "runs", metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("sweep_id", Integer, ForeignKey("sweeps.id", ondelete="CASCADE"), nullable=False),
    Column("name", String(255), nullable=False),
    Column("cell", Text, nullable=False),
    Column("params", Text, nullable=False),
    Column("labels", Text, nullable=False),
    Column("seed", Integer, nullable=False),
    Column("status", String(16), nullable=False),
    Column("error", Text),
    Column("started", Float),
    Column("finished", Float),
    Column("heartbeat", Float),
    Column("host", String(255)),
    Column("best_fitness", Float),
    Column("evaluations", BigInteger),
    Column("generations", Integer),
    Column("evaluations_to_success", BigInteger),
    Column("wall_s", Float),
    Column("note", Text),
    # The sha256 of the resolved config the sweep gives the run (runner.config_record).
    Column("config_sha256", String(64)),
    # The driver process holding a running run, to tell a live holder from a killed one.
    Column("pid", Integer),
    UniqueConstraint("sweep_id", "name", name="runs_sweep_name"),
    Index("runs_sweep_status", "sweep_id", "status"),
)

generations = Table(
    "generations", metadata,
    Column("run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True),
    Column("generation", Integer, primary_key=True, autoincrement=False),
    *(Column(c, BigInteger if c == "evaluations" else Float)
      for c in HISTORY_COLUMNS if c != "generation"),
)

champions = Table(
    "champions", metadata,
    Column("run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True,
           autoincrement=False),
    Column("genome", Text, nullable=False),
    Column("fitness", Float),
    Column("labels", Text, nullable=False),
    Column("generation", Integer),
)


# ---------------------------------------------------------------------------- the file
def create_wal_database(path: Path, origin: str | None = None) -> None:
    """Make an empty SQLite database already in WAL mode, then put it in place: switching a
    new file to WAL writes its header under a rollback journal, and a reader opening it
    just then would find it locked."""
    import os
    import sqlite3

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        conn = sqlite3.connect(tmp)
        try:
            conn.execute("PRAGMA journal_mode = WAL")
        finally:
            conn.close()
        try:
            os.link(tmp, path)  # never replaces a database another driver just made
        except FileExistsError:
            pass
    except (OSError, sqlite3.Error) as e:
        why = getattr(e, "strerror", None) or str(e)
        if not path.parent.is_dir():
            why = f"no folder {path.parent}"
        raise UserError(f"{origin or path}: cannot create the results database ({why})") \
            from None
    finally:
        for leftover in (tmp, tmp.with_name(tmp.name + "-wal"), tmp.with_name(tmp.name + "-shm")):
            leftover.unlink(missing_ok=True)


# ---------------------------------------------------------------------------- versions
def revision_of(conn: Connection) -> str | None:
    """The revision the database is at (None: no ``alembic_version`` table, or empty)."""
    if not sa.inspect(conn).has_table(VERSION_TABLE):
        return None
    found = conn.exec_driver_sql(f"SELECT version_num FROM {VERSION_TABLE}").scalars().all()
    return str(found[0]) if found else None


def check_revision(conn: Connection, origin: str) -> str | None:
    """The database's revision, refused in one line when this evobots does not know it."""
    rev = revision_of(conn)
    if rev is not None and rev not in REVISIONS:
        raise UserError(f"{origin}: the results database is of a newer evobots (schema "
                        f"revision {rev}; this one knows up to {HEAD}); upgrade evobots to "
                        "use it")
    return rev


def _alembic(conn: Connection) -> Any:
    """Alembic's config for the package's scripts, migrating on ``conn``."""
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.attributes["connection"] = conn
    return config


@cache
def script_revisions() -> tuple[str, ...]:
    """The revisions of the migration scripts, oldest first."""
    from alembic.script import ScriptDirectory

    script = ScriptDirectory(str(MIGRATIONS))
    return tuple(reversed([s.revision for s in script.walk_revisions()]))


def migrate(conn: Connection, origin: str) -> None:
    """Bring the database to :data:`HEAD` inside the caller's transaction: create it, stamp
    one of an evobots before versioning, upgrade an older revision; refuse a newer one."""
    from alembic import command

    if conn.dialect.name == "postgresql":
        conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({LOCK_KEY})")
    rev = check_revision(conn, origin)
    if rev == HEAD:
        return
    config = _alembic(conn)
    if rev is None and sa.inspect(conn).has_table("runs"):
        have = {c["name"] for c in sa.inspect(conn).get_columns("runs")}
        for name, kind in ADDED_COLUMNS.items():
            if name not in have:
                conn.exec_driver_sql(f"ALTER TABLE runs ADD COLUMN {name} {kind}")
        with _ALEMBIC:
            command.stamp(config, INITIAL)
    with _ALEMBIC:
        command.upgrade(config, HEAD)
