"""The sweep results database on a real PostgreSQL server: a team's database shared by
several sweeps, reruns that add nothing, --status against the same URL.

The fixture starts Debian's server (initdb and pg_ctl from /usr/lib/postgresql/*/bin) in a
temporary data directory, listening only on a Unix socket there, and stops it at the end.
As root it runs the server as the ``postgres`` system user (or ``nobody``), since initdb
refuses root. Where no server can be started the tests are skipped with the reason, except
under ``CI=true``, where that is a failure.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from evobots import cli
from evobots.runs.sweep import load_sweep
from tests.test_results_db import CRASHY, FUNCTION_CONFIG, TINY


def _unavailable(reason: str) -> None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"PostgreSQL is required under CI=true: {reason}")
    pytest.skip(reason)


def _server_user() -> str | None:
    """The user to run the server as: None for this one, a system user for root."""
    if os.geteuid() != 0:
        return None
    for name in ("postgres", "nobody"):
        try:
            pwd.getpwnam(name)
        except KeyError:
            continue
        return name
    return None


@pytest.fixture(scope="module")
def postgres() -> Iterator[str]:
    """A URL (``postgresql://`` form) of a fresh database on a server of our own."""
    bins = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if not bins:
        _unavailable("no /usr/lib/postgresql/*/bin/initdb (scripts/system-deps installs it)")
    bindir = Path(bins[-1]).parent
    try:
        import psycopg
    except ImportError:
        _unavailable("psycopg is not installed (pip install 'evobots[postgres]')")
    user = _server_user()
    if os.geteuid() == 0 and user is None:
        _unavailable("running as root and no postgres or nobody user to run the server")
    # Not under pytest's tmp_path: its parents are root's alone, and the server's user
    # must reach the socket and data directories.
    root = Path(tempfile.mkdtemp(prefix="evobots-pg-"))
    data, log = root / "data", root / "server.log"
    prefix = ["runuser", "-u", user, "--"] if user else []
    if user:
        info = pwd.getpwnam(user)
        os.chown(root, info.pw_uid, info.pw_gid)

    def call(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*prefix, *args], capture_output=True, text=True, timeout=120)

    started = False
    try:
        made = call(str(bindir / "initdb"), "-D", str(data), "-U", "evobots",
                    "--auth=trust", "-E", "UTF8", "--no-sync")
        if made.returncode:
            _unavailable(f"initdb failed: {(made.stderr or made.stdout).strip()[-300:]}")
        up = call(str(bindir / "pg_ctl"), "-D", str(data), "-l", str(log), "-w", "-t", "60",
                  "-o", f"-k {root} -c listen_addresses='' -p 5432 -c fsync=off", "start")
        if up.returncode:
            tail = log.read_text()[-300:] if log.exists() else up.stderr
            _unavailable(f"pg_ctl start failed: {tail.strip()}")
        started = True
        with psycopg.connect(host=str(root), user="evobots", dbname="postgres",
                             autocommit=True) as conn:
            conn.execute("CREATE DATABASE sweeps")
        yield f"postgresql://evobots@/sweeps?host={root}"
    finally:
        if started:
            call(str(bindir / "pg_ctl"), "-D", str(data), "-m", "fast", "-w", "stop")
        shutil.rmtree(root, ignore_errors=True)


def _query(url: str, sql: str) -> list[tuple]:
    import psycopg

    host = url.split("host=", 1)[1]
    with psycopg.connect(host=host, user="evobots", dbname="sweeps") as conn:
        return conn.execute(sql).fetchall()


def _execute(url: str, sql: str) -> None:
    import psycopg

    host = url.split("host=", 1)[1]
    with psycopg.connect(host=host, user="evobots", dbname="sweeps") as conn:
        conn.execute(sql)


def test_a_sweep_records_its_runs_in_postgres_and_a_rerun_adds_nothing(postgres, tmp_path,
                                                                       capsys):
    sweep_file = tmp_path / "tiny.toml"
    sweep_file.write_text(TINY)
    out = tmp_path / "a"
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--db", postgres]) == 0
    assert not (out / "results.db").exists()
    cells = load_sweep(str(sweep_file)).cells()
    rows = _query(postgres, "select r.name, r.status, r.best_fitness from runs r "
                            "join sweeps s on s.id = r.sweep_id order by r.name")
    assert [r[0] for r in rows] == sorted(c.name for c in cells)
    assert all(r[1] == "finished" and r[2] is not None for r in rows)
    gens = _query(postgres, "select count(*) from generations")[0][0]
    assert gens == sum(len((out / c.name / "history.csv").read_text().splitlines()) - 1
                       for c in cells)
    before = _query(postgres, "select id, started, finished from runs order by id")
    capsys.readouterr()
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--db", postgres]) == 0
    assert "running" not in capsys.readouterr().err
    assert _query(postgres, "select id, started, finished from runs order by id") == before

    # A second sweep shares the database; each --status shows its own runs only.
    other = tmp_path / "b"
    assert cli.main(["sweep", str(sweep_file), "--out", str(other), "--db", postgres,
                     "--seeds", "1"]) == 0
    assert _query(postgres, "select count(*) from sweeps") == [(2,)]
    capsys.readouterr()
    assert cli.main(["sweep", "--status", str(out), "--db", postgres]) == 0
    status = capsys.readouterr().out.splitlines()
    assert "postgresql+psycopg://evobots@/sweeps" in status[0]
    assert status[-1].split() == ["total", str(len(cells)), "0", "0", "0", "0"]
    # The folder names its database, so --status needs no --db.
    assert cli.main(["sweep", "--status", str(other)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].split() == ["total", "2", "0", "0", "0",
                                                                "0"]


def test_a_postgres_database_gets_the_head_revision_and_an_older_one_is_stamped(
        postgres, tmp_path, capsys):
    sweep_file = tmp_path / "tiny.toml"
    sweep_file.write_text(TINY)
    out = tmp_path / "v"
    args = ["sweep", str(sweep_file), "--out", str(out), "--db", postgres, "--seeds", "1"]
    assert cli.main(args) == 0
    assert _query(postgres, "select version_num from alembic_version") == [("0001",)]
    # As an evobots from before the schema's versions left it: the same tables, no version.
    _execute(postgres, "drop table alembic_version")
    capsys.readouterr()
    assert cli.main(args) == 0
    assert capsys.readouterr().err.count("finished before, skipped") == 2
    assert _query(postgres, "select version_num from alembic_version") == [("0001",)]
    # A newer evobots's database is refused in one line.
    _execute(postgres, "update alembic_version set version_num = '0099'")
    try:
        assert cli.main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "newer evobots (schema revision 0099" in err
    finally:
        _execute(postgres, "update alembic_version set version_num = '0001'")


def test_the_report_of_a_postgres_sweep_reads_its_failed_runs(postgres, tmp_path, capsys):
    (tmp_path / "fn.toml").write_text(FUNCTION_CONFIG)
    path = tmp_path / "crashy.toml"
    path.write_text(CRASHY.format(base=tmp_path / "fn.toml"))
    out = tmp_path / "c"
    assert cli.main(["sweep", str(path), "--out", str(out), "--db", postgres]) == 1
    assert not (out / "results.db").exists()
    assert cli.main(["report", str(out)]) == 0
    md = (out / "summary.md").read_text()
    # Only the database knows why these runs have no best.json.
    assert "| g7-01 | 7 | failed | ValueError: seven genes are bad luck |" in md
    assert "| g7-02 | 7 | failed | ValueError: seven genes are bad luck |" in md
