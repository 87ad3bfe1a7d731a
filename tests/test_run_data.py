"""A run directory is data, never code: reading one someone sent you runs none of theirs.

A pickle whose ``__reduce__`` touches a marker file is planted in every file of a run
directory, of a sweep folder and in every text column of its results.db; ``show``,
``table``, ``plot``, ``report``, ``resume`` and ``open_run`` then either work or refuse in
one line, and the marker never appears. The same payload as a function kept by value runs
only with ``--trust`` (which shows the payload is live: these tests can fail). Also: the
checkpoint format round-trips every optimizer's state exactly, pickled checkpoints of
earlier versions resume only with ``--trust`` (and a warning) to the uninterrupted history,
and a function kept by reference refuses an edited source.
"""

from __future__ import annotations

import base64
import hashlib
import pickle
import sqlite3
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

import evobots
from evobots.config import build_config, load_run_config
from evobots.errors import UserError
from evobots.runs import RunLoop, statedata
from evobots.runs.config_record import config_record
from evobots.runs.experiment import Experiment
from evobots.runs.store import RunStore

from .conftest import read_history


class Payload:
    """Unpickling this touches ``marker``: the code a malicious run directory would run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.marker,))


def payload(marker: Path, protocol: int = pickle.HIGHEST_PROTOCOL) -> bytes:
    return pickle.dumps(Payload(marker), protocol=protocol)


def test_the_payload_is_live(tmp_path):
    """The planted bytes do run code when unpickled: the tests below could fail."""
    marker = tmp_path / "ran"
    for protocol in (0, 2, pickle.HIGHEST_PROTOCOL):
        pickle.loads(payload(marker, protocol))
        assert marker.exists()
        marker.unlink()


def _one_line_or_ok(r, what: str) -> None:
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in r.stderr, f"{what}: {r.stderr}"


def _open_run(path: Path) -> None:
    """Everything open_run offers for reading: each works or is a one-line UserError."""
    try:
        run = evobots.open_run(path)
    except UserError as e:
        assert "\n" not in str(e)
        return
    for read in (repr, len, lambda r: r.history, lambda r: r.individuals,
                 lambda r: r.best, lambda r: r.config, lambda r: r.finished):
        try:
            read(run)
        except UserError as e:
            assert "\n" not in str(e), str(e)


def _every_reader(run_cli, run: Path, marker: Path, extra: list[list[str]] = ()) -> None:
    """show, table, plot, report, resume and open_run on ``run``; the marker stays absent."""
    for args in (["show", str(run)], ["table", str(run)], ["plot", str(run)],
                 ["report", str(run), "--force"], ["resume", str(run), "--quiet"], *extra):
        r = run_cli(*args)
        assert not marker.exists(), f"{args} ran the payload"
        _one_line_or_ok(r, " ".join(args))
    _open_run(run)
    assert not marker.exists(), "open_run ran the payload"


def _small_run(run_cli, out: Path) -> Path:
    r = run_cli("run", "onemax", "--set", "ga.population=8", "--set", "ga.generations=3",
                "--set", "onemax.bits=12", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    from evobots.cli import main

    out = tmp_path_factory.mktemp("runs") / "r"
    assert main(["run", "onemax", "--set", "ga.population=8", "--set", "ga.generations=3",
                 "--set", "onemax.bits=12", "--out", str(out), "--quiet"]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True)
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


RUN_FILES = ["config.toml", "history.csv", "fitness.f64", "checkpoint", "best.json",
             "fitness.png"]


@pytest.mark.parametrize("name", [*RUN_FILES, "all"])
def test_a_payload_in_any_file_of_a_run_never_runs(run_cli, finished_run, tmp_path, name):
    assert sorted(p.name for p in finished_run.iterdir()) == sorted(RUN_FILES)
    run = _copy(finished_run, tmp_path / "run")
    marker = tmp_path / "ran"
    for f in RUN_FILES if name == "all" else [name]:
        (run / f).write_bytes(payload(marker))
    _every_reader(run_cli, run, marker)


@pytest.mark.parametrize("protocol", [0, 2])
def test_an_old_protocol_pickle_as_checkpoint_is_refused_unread(run_cli, finished_run,
                                                                tmp_path, protocol):
    run = _copy(finished_run, tmp_path / "run")
    marker = tmp_path / "ran"
    (run / "checkpoint").write_bytes(payload(marker, protocol))
    (run / "best.json").unlink()  # unfinished: show and resume read the checkpoint
    _every_reader(run_cli, run, marker)
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and "checkpoint" in r.stderr


def test_a_payload_inside_the_checkpoint_zip_is_refused_unread(run_cli, finished_run,
                                                               tmp_path):
    """An object array (numpy keeps those as pickles) in place of the population."""
    import io
    import zipfile

    run = _copy(finished_run, tmp_path / "run")
    marker = tmp_path / "ran"
    data = (run / "checkpoint").read_bytes()
    z = zipfile.ZipFile(io.BytesIO(data))
    buf = io.BytesIO()
    evil = io.BytesIO()
    np.save(evil, np.array([Payload(marker)], dtype=object), allow_pickle=True)
    with zipfile.ZipFile(buf, "w") as out:
        for item in z.namelist():
            out.writestr(item, evil.getvalue() if item.endswith(".npy") else z.read(item))
    (run / "checkpoint").write_bytes(buf.getvalue())
    (run / "best.json").unlink()
    _every_reader(run_cli, run, marker)
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and "unreadable checkpoint" in r.stderr


SWEEP = """
description = "tiny onemax"
base = "onemax"
seeds = 1
name = "p{population}-{seed:02d}"
[set]
"onemax.bits" = 12
"ga.generations" = 3
[grid]
"ga.population" = [6, 8]
"""


def _text_columns(db: Path) -> list[tuple[str, str]]:
    with sqlite3.connect(db) as conn:
        tables = [t for (t,) in conn.execute("select name from sqlite_master "
                                             "where type = 'table'")]
        return [(t, col) for t in tables
                for (_, col, kind, *_rest) in conn.execute(f"pragma table_info({t})")
                if kind.upper() in ("TEXT", "") or kind.upper().startswith("VARCHAR")]


@pytest.mark.parametrize("how", ["columns", "file"])
def test_a_payload_in_a_sweep_folder_and_its_database_never_runs(run_cli, tmp_path, how):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SWEEP)
    out = tmp_path / "sw"
    r = run_cli("sweep", str(spec), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    marker = tmp_path / "ran"
    db = out / "results.db"
    if how == "file":
        for f in out.iterdir():
            if f.is_file():
                f.write_bytes(payload(marker))
    else:
        columns = _text_columns(db)
        assert ("runs", "params") in columns and ("champions", "genome") in columns
        with sqlite3.connect(db) as conn:
            for table, col in columns:
                # Unpickling stops at the payload's end: the row id after it keeps unique
                # columns unique, and the payload live.
                for (rowid,) in conn.execute(f"select rowid from {table}").fetchall():
                    conn.execute(f"update {table} set {col} = ? where rowid = ?",
                                 (payload(marker) + str(rowid).encode(), rowid))
    run = out / "p6-01"
    assert run.is_dir()
    _every_reader(run_cli, run, marker,
                  extra=[["table", str(out)], ["report", str(out), "--force"]])


# --------------------------------------------------------------------------- functions
def _closure(offset: float):
    def fitness(x):
        return -(x ** 2).sum(axis=1) + offset
    return fitness


def test_a_function_by_value_runs_only_with_trust(run_cli, tmp_path):
    run = tmp_path / "v"
    kw = {"population": 8, "generations": 3, "seed": 2}
    fn = _closure(1.0)
    evobots.evolve(fn, evobots.RealSpace.box(-1, 1, 3), out=run, store_function="value",
                   **kw)
    function = tomllib.loads((run / "config.toml").read_text())["function"]
    assert function["name"].endswith("_closure.<locals>.fitness") and function["pickle"]
    before = {f.name: f.read_bytes() for f in run.iterdir()}
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "function.pickle holds code stored by value" in r.stderr
    assert f"`evobots resume {run} --trust`" in r.stderr
    assert {f.name: f.read_bytes() for f in run.iterdir()} == before
    with pytest.raises(UserError, match=r"use Run.resume\(trust=True\)$"):
        evobots.open_run(run).resume()
    # Trusted, it loads the stored function and rewrites the same outputs.
    r = run_cli("resume", str(run), "--quiet", "--trust")
    assert r.returncode == 0 and "already finished" in r.stdout, r.stderr
    assert (run / "best.json").read_bytes() == before["best.json"]
    assert evobots.open_run(run).resume(trust=True).finished
    assert (run / "history.csv").read_bytes() == before["history.csv"]
    # Its config.toml repeats the run, function and all, only when trusted too.
    again = tmp_path / "again"
    args = ["run", str(run / "config.toml"), "--out", str(again), "--quiet"]
    r = run_cli(*args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not again.exists()
    assert f"`evobots run {run / 'config.toml'} --trust`" in r.stderr
    r = run_cli(*args, "--trust")
    assert r.returncode == 0, r.stderr
    assert read_history(again / "history.csv") == read_history(run / "history.csv")


def _forge(run: Path, marker: Path) -> None:
    """What a malicious sender does: the payload as the function kept by value, the
    checkpoint's config record made to match (it is data; anyone can write it)."""
    config = tomllib.loads((run / "config.toml").read_text().split("\n", 1)[1])
    config["function"]["pickle"] = base64.b64encode(payload(marker)).decode()
    header = (run / "config.toml").read_text().split("\n", 1)[0]
    (run / "config.toml").write_text(header + "\n" + tomli_w.dumps(config))
    store = RunStore(run)
    state = store.load_checkpoint()
    assert state is not None
    state.pop("format")
    # Validating a config that holds a pickle reads it as text only, never loads it.
    data, digest = config_record(load_run_config(store.config)[0])
    state["config"], state["config_sha256"] = data, digest
    store.save_checkpoint(state)


def test_a_forged_function_by_value_never_runs_without_trust(run_cli, tmp_path):
    run = tmp_path / "v"
    evobots.evolve(_closure(0.0), evobots.RealSpace.box(-1, 1, 3), out=run, population=8,
                   generations=3, store_function="value")
    marker = tmp_path / "ran"
    _forge(run, marker)
    (run / "best.json").unlink()  # unfinished: resume would evaluate at once
    _every_reader(run_cli, run, marker,
                  extra=[["run", str(run / "config.toml"), "--out", str(tmp_path / "again"),
                          "--quiet"]])
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and "--trust" in r.stderr
    # Trusted, the stored function is loaded, and with it the payload runs: --trust means it.
    run_cli("resume", str(run), "--quiet", "--trust")
    assert marker.exists()


def test_a_function_by_reference_refuses_an_edited_source(run_cli, tmp_path, monkeypatch):
    module = tmp_path / "mine_fitness.py"
    module.write_text("def score(x):\n    return x.sum(axis=1)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    mine = importlib.import_module("mine_fitness")
    run = tmp_path / "ref"
    evobots.evolve(mine.score, evobots.BitSpace(10), out=run, population=8, generations=4)
    function = tomllib.loads((run / "config.toml").read_text())["function"]
    source = module.read_text()
    assert function == {**function, "name": "mine_fitness:score", "pickle": "",
                        "source_sha256": hashlib.sha256(source.encode()).hexdigest()}
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr  # unchanged: imported by name, no trust needed
    module.write_text("def score(x):\n    return -x.sum(axis=1)\n")
    sys.modules.pop("mine_fitness")
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "function.source_sha256: the source of mine_fitness:score differs" in r.stderr


def test_a_lambda_kept_by_reference_resumes_only_in_its_evolve(run_cli, tmp_path):
    run = tmp_path / "lam"
    fn = lambda x: x.sum(axis=1)  # noqa: E731 - a lambda is the case under test
    space = evobots.BitSpace(10)
    evobots.evolve(fn, space, out=run, population=8, generations=6)
    function = tomllib.loads((run / "config.toml").read_text())["function"]
    assert function["name"].endswith("<lambda>") and function["pickle"] == ""
    full = read_history(run / "history.csv")
    # Back to after generation 2, as a kill leaves it; the CLI cannot load a lambda.
    _cut_back(run, 3, fn)
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and "evolve(..., resume=True)" in r.stderr
    again = evobots.evolve(fn, space, out=run, population=8, generations=6, resume=True)
    assert read_history(run / "history.csv") == full and again.finished


# --------------------------------------------------------------------------- checkpoints
def _cut_back(run: Path, generations: int, fn: Any = None) -> None:
    """Make ``run`` what a kill after ``generations`` generations leaves, by running the
    same config that far (its checkpoint then is the one a kill would leave); ``fn``: the
    run's fitness function, when the config cannot import it."""
    import contextlib

    from evobots.environments.function import live_function

    config, preset = load_run_config(run / "config.toml")
    scratch = run.with_name(run.name + "-cut")
    with live_function(fn) if fn is not None else contextlib.nullcontext():
        runner = RunLoop.create(config, scratch, preset=preset or "x")
        for _ in range(generations):
            runner.step()
        runner.save()
        runner.release()
    for f in list(run.iterdir()):
        f.unlink()
    for f in scratch.iterdir():
        (run / f.name).write_bytes(f.read_bytes())


def _same(a: Any, b: Any, key: str = "") -> None:
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b), key
    elif isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), key
        for k in a:
            _same(a[k], b[k], f"{key}.{k}")
    elif isinstance(a, list | tuple):
        assert isinstance(b, list) and len(a) == len(b), key
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{key}[{i}]")
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), key
    else:
        assert type(a) is type(b) or (isinstance(a, int) and isinstance(b, int)), key
        assert a == b, key


@pytest.mark.parametrize("spec,sets", [
    ("onemax", ["ga.population=10", "onemax.bits=16", "ga.generations=6"]),
    ("cgp-parity3", ["es.generations=6"]),
    ("light-seeker", ["ga.population=6", "ga.generations=4"]),
])
def test_every_optimizer_state_round_trips_as_data_mid_ask(spec, sets):
    """After every generation, and between an ask and its tell, the state stored as data
    and loaded into a fresh optimizer continues exactly as the original does."""
    config, _ = build_config(spec, sets, 3)
    a, b = Experiment.assemble(config), Experiment.assemble(config)
    while not a.done:
        for asked in (False, True):
            if asked:
                a.ask()
            state = a.optimizer.state()
            back = statedata.decode(statedata.encode({"optimizer": state}))["optimizer"]
            _same(state, back)
            b.optimizer.load_state(back)
            ga, ka = a.ask()
            gb, kb = b.ask()
            assert np.array_equal(ga, gb) and np.array_equal(ka, kb)
        fit = a.environment.evaluate(ga, ka).fitness
        a.optimizer.tell(fit)
        b.optimizer.tell(fit)
        _same(a.optimizer.state(), b.optimizer.state())


def test_the_checkpoint_is_data_and_a_resume_from_it_is_the_uninterrupted_run(run_cli,
                                                                             tmp_path):
    full = _small_run(run_cli, tmp_path / "full")
    data = (full / "checkpoint").read_bytes()
    assert data.startswith(statedata.ZIP_MAGIC) and b"pickle" not in data
    with np.load(full / "checkpoint", allow_pickle=False) as z:  # an .npz, read as one
        assert "state.json" in z.files
    part = tmp_path / "part"
    part.mkdir()
    for f in full.iterdir():
        (part / f.name).write_bytes(f.read_bytes())
    _cut_back(part, 1)
    r = run_cli("resume", str(part), "--quiet")
    assert r.returncode == 0, r.stderr
    assert read_history(part / "history.csv") == read_history(full / "history.csv")
    assert (part / "fitness.f64").read_bytes() == (full / "fitness.f64").read_bytes()
    _same(statedata.decode((full / "checkpoint").read_bytes())["optimizer"],
          statedata.decode((part / "checkpoint").read_bytes())["optimizer"])


def _legacy(run: Path) -> None:
    """Rewrite ``run``'s checkpoint as evobots wrote it before (format 3, a pickle)."""
    state = statedata.decode((run / "checkpoint").read_bytes())
    state["format"] = 3
    opt = state["optimizer"]
    opt["best_origin"] = tuple(opt["best_origin"])
    (run / "checkpoint").write_bytes(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def test_an_old_pickled_checkpoint_resumes_only_with_trust_and_one_warning(run_cli,
                                                                           tmp_path):
    full = _small_run(run_cli, tmp_path / "full")
    old = tmp_path / "old"
    old.mkdir()
    for f in full.iterdir():
        (old / f.name).write_bytes(f.read_bytes())
    _cut_back(old, 1)
    _legacy(old)
    before = {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in old.iterdir()}
    r = run_cli("show", str(old))
    assert r.returncode == 0 and f"evobots resume {old} --trust" in r.stdout
    for args in (["resume", str(old), "--quiet"], ["plot", str(old)]):
        r = run_cli(*args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "a pickled checkpoint from an earlier evobots" in r.stderr
        assert f"`evobots resume {old} --trust`" in r.stderr
    with pytest.raises(UserError, match=r"Run.resume\(trust=True\) reads it once"):
        evobots.open_run(old).resume()
    assert {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in old.iterdir()} == before
    r = run_cli("resume", str(old), "--quiet", "--trust")
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "pickled checkpoint" in warnings[0]
    assert read_history(old / "history.csv") == read_history(full / "history.csv")
    assert (old / "checkpoint").read_bytes().startswith(statedata.ZIP_MAGIC)
    r = run_cli("resume", str(old), "--quiet")  # data now: no trust needed
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr


def test_a_reference_into_the_standard_library_is_refused(run_cli, tmp_path):
    """pickle._loads reads an array of bytes as a pickle: a run naming it, with a payload
    as its population, would run code on resume. A reference names the user's own code."""
    marker = tmp_path / "ran"
    pickle._loads(np.frombuffer(payload(marker), dtype=np.uint8)[None])
    assert marker.exists()  # the gadget is real
    marker.unlink()
    run = tmp_path / "ref"
    evobots.evolve(_bits_sum, evobots.BitSpace(10), out=run, population=8, generations=3)
    text = (run / "config.toml").read_text()
    (run / "config.toml").write_text(text.replace("tests.test_run_data:_bits_sum",
                                                  "pickle:_loads"))
    store = RunStore(run)
    state = store.load_checkpoint()
    assert state is not None
    state.pop("format")
    state["config"], state["config_sha256"] = config_record(load_run_config(store.config)[0])
    store.save_checkpoint(state)
    (run / "best.json").unlink()
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "function.name = 'pickle:_loads': a function of pickle, not one of yours" in r.stderr
    assert not marker.exists()


def _bits_sum(x):
    return x.sum(axis=1)


def test_a_ray_address_from_the_run_directory_is_not_dialled_unasked(run_cli, finished_run,
                                                                     tmp_path):
    """A Ray cluster's replies are pickles: resume goes to one only when told so."""
    run = _copy(finished_run, tmp_path / "run")
    text = (run / "config.toml").read_text()
    assert '[evaluator]\nkind = "auto"\n' in text
    (run / "config.toml").write_text(text.replace(
        '[evaluator]\nkind = "auto"\n', '[evaluator]\nkind = "ray"\naddress = "127.0.0.1:1"\n'))
    (run / "best.json").unlink()
    before = {f.name: f.read_bytes() for f in run.iterdir()}
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "evaluator.address = '127.0.0.1:1' would send this run to that Ray cluster" in r.stderr
    assert {f.name: f.read_bytes() for f in run.iterdir()} == before
    r = run_cli("resume", str(run), "--quiet", "--executor", "auto")
    assert r.returncode == 0, r.stderr
    assert read_history(run / "history.csv") == read_history(finished_run / "history.csv")
