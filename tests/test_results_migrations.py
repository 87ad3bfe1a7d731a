"""The results database's schema versions: a new database at the head revision, revision
0001 equal to the tables the code uses, a database of an evobots from before versioning
stamped (its missing columns added) and still read by the sweep, one of a newer evobots
refused in one line, and drivers opening one new database at once migrating it once."""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

import pytest
import sqlalchemy as sa

from evobots import cli
from evobots.errors import UserError
from evobots.runs import db_schema
from evobots.runs.db import ResultsDB
from tests.test_results_db import TINY


def _sql(path: Path, query: str) -> list[tuple]:
    with sqlite3.connect(path) as conn:
        return conn.execute(query).fetchall()


def _version(path: Path) -> list[tuple]:
    return _sql(path, "select version_num from alembic_version")


def test_a_new_database_is_at_the_head_and_revision_0001_is_the_codes_schema(tmp_path):
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext

    assert db_schema.script_revisions() == db_schema.REVISIONS  # the readers' list is true
    path = tmp_path / "results.db"
    ResultsDB(f"sqlite:///{path}", writer=True).close()
    assert _version(path) == [(db_schema.HEAD,)] == [("0001",)]
    engine = sa.create_engine(f"sqlite:///{path}")
    with engine.connect() as conn:
        # Tables, columns, types, keys and indexes as the code declares them.
        assert compare_metadata(MigrationContext.configure(conn), db_schema.metadata) == []
    engine.dispose()
    # Opening it again changes nothing.
    ResultsDB(f"sqlite:///{path}", writer=True).close()
    assert _version(path) == [("0001",)]


def _old_database(path: Path, *, columns: bool) -> None:
    """A database as evobots made it before versioning (``metadata.create_all``), with one
    sweep and run; ``columns=False``: from before config_sha256 and pid too."""
    engine = sa.create_engine(f"sqlite:///{path}")
    db_schema.metadata.create_all(engine)
    with engine.begin() as conn:
        conn.exec_driver_sql(
            "insert into sweeps (uuid, name, description, source, spec, base, metrics, out, "
            "host, created, updated) values ('u-1', 's', '', '', '', 'onemax', '[]', '/x', "
            "'h', 0, 0)")
        conn.exec_driver_sql(
            "insert into runs (sweep_id, name, cell, params, labels, seed, status, error) "
            "values (1, 'r01', 'c', '{}', '{}', 1, 'failed', 'ValueError: old')")
        if not columns:
            conn.exec_driver_sql("alter table runs drop column pid")
            conn.exec_driver_sql("alter table runs drop column config_sha256")
    engine.dispose()


@pytest.mark.parametrize("columns", [True, False], ids=["same tables", "before config hashes"])
def test_a_database_of_an_earlier_evobots_is_stamped_and_keeps_its_rows(tmp_path, columns):
    path = tmp_path / "results.db"
    _old_database(path, columns=columns)
    url = f"sqlite:///{path}"
    reader = ResultsDB(url)  # a reader reads it as it is, and changes nothing
    assert [(s.name, s.status, s.pid) for s in reader.states(1)] == [("r01", "failed", None)]
    reader.close()
    assert "alembic_version" not in {t for (t,) in _sql(
        path, "select name from sqlite_master where type = 'table'")}
    ResultsDB(url, writer=True).close()
    assert _version(path) == [("0001",)]
    assert {"pid", "config_sha256"} <= {c[1] for c in _sql(path, "pragma table_info(runs)")}
    db = ResultsDB(url)
    assert [(s.name, s.status, s.error) for s in db.states(1)] == [
        ("r01", "failed", "ValueError: old")]
    db.close()


def test_a_database_of_a_newer_evobots_is_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "results.db"
    ResultsDB(f"sqlite:///{path}", writer=True).close()
    with sqlite3.connect(path) as conn:
        conn.execute("update alembic_version set version_num = '0099'")
    for writer in (True, False):
        with pytest.raises(UserError) as e:
            ResultsDB(f"sqlite:///{path}", writer=writer, origin="OUT/results.db")
        assert str(e.value) == ("OUT/results.db: the results database is of a newer evobots "
                                "(schema revision 0099; this one knows up to 0001); "
                                "upgrade evobots to use it")
    assert _version(path) == [("0099",)]  # and left as it was


def test_drivers_opening_one_new_database_at_once_migrate_it_once(tmp_path):
    # The empty file first (as the first driver makes it); then four drivers at once, each
    # finding no tables, race to migrate it.
    path = tmp_path / "results.db"
    with sqlite3.connect(path) as conn:
        conn.execute("pragma journal_mode = wal")
    url = f"sqlite:///{path}"
    errors: list[BaseException] = []
    barrier = threading.Barrier(4)

    def open_it() -> None:
        try:
            barrier.wait()
            ResultsDB(url, writer=True).close()
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=open_it) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert _version(path) == [("0001",)]


@pytest.mark.parametrize("columns", [True, False], ids=["same tables", "before config hashes"])
def test_a_sweep_goes_on_in_its_database_of_an_earlier_evobots(tmp_path, capsys, columns):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--seeds", "1"]) == 0
    db = out / "results.db"
    # What an earlier evobots left: the same tables (revision 0001 is them), no version.
    with sqlite3.connect(db) as conn:
        conn.execute("drop table alembic_version")
        if not columns:
            conn.execute("alter table runs drop column pid")
            conn.execute("alter table runs drop column config_sha256")
    rows = _sql(db, "select name, status, best_fitness from runs order by name")
    capsys.readouterr()
    assert cli.main(["sweep", str(spec), "--out", str(out), "--seeds", "1"]) == 0
    err = capsys.readouterr().err
    assert err.count("finished before, skipped") == 2 and "running" not in err
    assert _version(db) == [("0001",)]
    assert _sql(db, "select name, status, best_fitness from runs order by name") == rows
    assert all(h for (h,) in _sql(db, "select config_sha256 from runs"))
    assert cli.main(["sweep", "--status", str(out)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].split() == ["total", "2", "0", "0", "0",
                                                                "0"]
    # A newer evobots's database: the sweep and --status refuse it in one line.
    with sqlite3.connect(db) as conn:
        conn.execute("update alembic_version set version_num = '0099'")
    for args in (["sweep", str(spec), "--out", str(out), "--seeds", "1"],
                 ["sweep", "--status", str(out)]):
        assert cli.main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "newer evobots (schema revision 0099" in err
