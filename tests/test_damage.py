"""Damaged runs, foreign folders and unwritable places: one line, exit status 2, nothing changed.

Each case copies a small finished run, damages it as a user, a disk or a kill could, runs one
command in this process (``evobots.cli.main``) and checks that the command says what is
wrong in one ``evobots: error:`` line and leaves every file as it found it.
"""

from __future__ import annotations

import gc
import os
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from evobots.cli import main

from .cli_helpers import evobots, hashes

TINY = ["--set", "ga.generations=5", "--set", "ga.population=10", "--set", "onemax.bits=20"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small finished OneMax run, made once; cases damage copies of it."""
    out = tmp_path_factory.mktemp("base") / "run"
    assert main(["run", "onemax", *TINY, "--out", str(out), "--quiet"]) == 0
    gc.collect()
    return out


@pytest.fixture
def run(finished: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "c"
    shutil.copytree(finished, copy)
    return copy


def refused(capsys: pytest.CaptureFixture[str], args: list[str], needle: str) -> str:
    code, _, err = evobots(capsys, *args)
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("evobots: error: ") and needle in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------ damaged run files
def _edit(name: str, old: str, new: str) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        text = (run / name).read_text()
        assert old in text, (old, text)
        (run / name).write_text(text.replace(old, new, 1))
    return damage


def _truncate(name: str, size: int) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        with open(run / name, "r+b") as f:
            f.truncate(size)
    return damage


def _history(edit: Callable[[list[bytes]], list[bytes]]) -> Callable[[Path], None]:
    """Rewrite history.csv's lines (each without its newline; the last is b"")."""
    def damage(run: Path) -> None:
        path = run / "history.csv"
        path.write_bytes(b"\n".join(edit(path.read_bytes().split(b"\n"))))
    return damage


def _replace_line(i: int, text: bytes) -> Callable[[Path], None]:
    return _history(lambda lines: [*lines[:i], text, *lines[i + 1:]])


def _unlink(name: str) -> Callable[[Path], None]:
    return lambda run: (run / name).unlink()


def _mkdir(name: str) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        (run / name).unlink(missing_ok=True)
        (run / name).mkdir()
    return damage


CASES = {
    # Resume checks the logs against the checkpoint instead of filling gaps with zeros.
    "fitness log cut short": (_truncate("fitness.f64", 100), ["resume", "{run}"],
                              "fitness.f64: holds 12 of the 50 fitness values the checkpoint"),
    "fitness log gone": (_unlink("fitness.f64"), ["resume", "{run}"], "fitness.f64: missing"),
    "history cut short": (_history(lambda lines: [*lines[:-3], b""]), ["resume", "{run}"],
                          "history.csv: holds 3 of the 5 generations the checkpoint records"),
    "history of another run": (_replace_line(2, b"1,20,9.0,9.0,9.0,0.0,0.5,9.0,0.001"),
                               ["resume", "{run}"],
                               "history.csv: its first 5 generations are not the ones"),
    "checkpoint deleted": (_unlink("checkpoint"), ["resume", "{run}"],
                           "checkpoint: missing, yet history.csv holds 5 generations"),
    # An edited config.toml belongs to another run: resuming or re-scoring it is refused.
    "population edited": (_edit("config.toml", "population = 10", "population = 12"),
                          ["resume", "{run}"],
                          "config.toml: optimizer.population changed from 10 to 12 since the run "
                          "started; undo the edit or start a new run"),
    "selection edited": (_edit("config.toml", 'selection = "tournament"',
                               'selection = "roulette"'), ["resume", "{run}"],
                         "optimizer.selection changed from 'tournament' to 'roulette'"),
    "seed edited": (_edit("config.toml", "seed = 0", "seed = 3"), ["export", "{run}",
                                                                  "--format", "x"],
                    "config.toml: seed changed from 0 to 3"),
    "bits edited": (_edit("config.toml", "bits = 20", "bits = 21"), ["export", "{run}",
                                                                    "--format", "x"],
                    "onemax.bits changed from 20 to 21"),
    # history.csv that cannot be read: the file and the line, never a traceback.
    "history not a number": (_replace_line(3, b"2,abc,1,1,1,0,0,1,0"), ["show", "{run}"],
                             "history.csv: line 4: evaluations 'abc' is not a number"),
    "history line cut": (_replace_line(3, b"2,30,1"), ["plot", "{run}"],
                         "history.csv: line 4: 3 values, not 9"),
    "history binary": (_replace_line(2, b"\x00\xff\xfe\x89PNG"), ["show", "{run}"],
                       "history.csv: line 3: not text"),
    "finished history cut mid-line": (_truncate("history.csv", 200), ["show", "{run}"],
                                      "cut short (no newline at the end)"),
    "history header": (_replace_line(0, b"gen,best"), ["plot", "{run}"],
                       "history.csv: line 1: not the history header"),
    # Places the command cannot write.
    "plot into /proc": (None, ["plot", "{run}", "--out", "/proc/x.png"],
                        "--out /proc/x.png: cannot write in /proc"),
    "lock file is a folder": (_mkdir(".lock"), ["resume", "{run}"],
                              ".lock: cannot open the run's lock file"),
    "fitness.png is a folder": (_mkdir("fitness.png"), ["plot", "{run}"],
                                "fitness.png: cannot write (Is a directory)"),
    # A folder that is not what the command was given.
    "no such run": (None, ["show", "{run}/nope"], "nope: no such run directory"),
    "not a run": (lambda run: (run / "empty").mkdir(), ["show", "{run}/empty"],
                  "empty: not a run directory (no history.csv)"),
    "config is a folder": (lambda run: (run / "my.toml").mkdir(), ["run", "{run}/my.toml"],
                           "my.toml: is a folder, not a config file"),
    "run folder as config": (None, ["run", "{run}", "--out", "{run}/again"],
                             "is a folder, not a config file; to repeat that run give"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_damaged_run_is_refused_in_one_line_and_left_alone(case, run, capsys):
    damage, args, needle = CASES[case]
    if damage:
        damage(run)
    before = hashes(run)
    refused(capsys, [a.replace("{run}", str(run)) for a in args], needle)
    assert hashes(run) == before


def test_only_more_than_the_checkpoint_is_cut_back(run, finished, capsys):
    """A kill between the appends and the checkpoint leaves longer logs: resume cuts them."""
    with open(run / "fitness.f64", "ab") as f:
        f.write(b"\0" * 13)
    with open(run / "history.csv", "a") as f:
        f.write("5,60,1")
    code, out, err = evobots(capsys, "resume", run, "--quiet")
    assert code == 0, err
    for name in ("fitness.f64", "history.csv"):
        assert (run / name).read_bytes() == (finished / name).read_bytes()


def test_what_never_changes_the_results_may_be_edited(run, capsys):
    _edit("config.toml", "workers = 1", "workers = 2")(run)
    _edit("config.toml", "description = ", 'description = "mine" # ')(run)
    (run / "config.toml").write_text((run / "config.toml").read_text() + "# a comment\n")
    code, out, err = evobots(capsys, "resume", run, "--quiet")
    assert code == 0 and "already finished" in out, err


# ------------------------------------------------------------------------ writing runs
def test_other_peoples_folders_are_never_written(tmp_path, capsys):
    mine = tmp_path / "d"
    mine.mkdir()
    (mine / "history.csv").write_text("x\n")
    (mine / "notes.txt").write_text("mine\n")
    before = hashes(mine)
    for force in ([], ["--force"]):
        line = refused(capsys, ["run", "x-squared", "--out", str(mine), "--quiet", *force],
                       f"--out {mine}: the folder holds files and no evobots run "
                       "(history.csv, notes.txt)")
        assert "--force starts over only in a run's folder" in line
        assert hashes(mine) == before and sorted(os.listdir(mine)) == ["history.csv",
                                                                        "notes.txt"]
    # An empty folder is fine.
    (tmp_path / "empty").mkdir()
    assert evobots(capsys, "run", "x-squared", "--out", tmp_path / "empty", "--quiet")[0] == 0


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["run", "x-squared", "--out", "", "--quiet"], "--out '': give a folder name")
    assert os.listdir(tmp_path) == []


def test_force_removes_what_the_old_run_owned_and_keeps_the_rest(run, capsys):
    """Over a run of another environment, nothing of its champion may pass for the new one's."""
    old = ["champion.mp4", "champion.png", "champion.gif", "robot.json", "replay.npz",
           "path.png", "path.gif", "best.lasm", "cgp.svg", "cgp.png", "controller.c",
           "controller.py", "replay.mp4", "champion.xml"]
    for name in old:
        (run / name).write_bytes(b"old")
    (run / "notes.txt").write_text("mine\n")
    (run / "sub").mkdir()
    code, _, err = evobots(capsys, "run", "x-squared", "--out", run, "--force", "--quiet")
    assert code == 0, err
    left = set(os.listdir(run))
    assert not left & set(old)
    assert {"notes.txt", "sub", "best.json", "history.csv", "config.toml"} <= left
    assert "preset: x-squared" in (run / "config.toml").read_text()


# ------------------------------------------------------------------------ reading runs
def test_a_table_goes_on_past_a_damaged_history(finished, tmp_path, capsys):
    sweep = tmp_path / "sweep"
    for name in ("a", "b"):
        shutil.copytree(finished, sweep / name)
    _replace_line(3, b"2,abc")(sweep / "b")
    code, out, err = evobots(capsys, "table", sweep, "--format", "csv")
    assert code == 0, err
    rows = dict(line.split(",", 1) for line in out.splitlines()[1:])
    assert rows["a"].endswith(",") and rows["b"].endswith(",damaged history.csv (line 4)")


def test_a_history_line_still_being_written_is_left_out_until_the_run_finishes(run, capsys):
    (run / "best.json").unlink()
    with open(run / "history.csv", "a") as f:
        f.write("5,60,1")  # a kill, or the run itself, is half-way through this line
    code, out, err = evobots(capsys, "show", run)
    assert code == 0, err
    assert "generations:  5" in out


def test_show_and_resume_agree_on_a_run_without_its_outputs(run, capsys):
    (run / "best.json").unlink()  # killed while writing the outputs
    code, out, _ = evobots(capsys, "show", run)
    assert code == 0
    assert f"status:       evolved (generations), outputs not written yet: evobots resume {run}" \
        in out
    code, out, err = evobots(capsys, "resume", run, "--quiet")
    assert code == 0, err
    assert out.startswith(f"{run}: the evolution had already finished; writing its outputs")
    assert "status:       finished (generations)" in evobots(capsys, "show", run)[1]


# ------------------------------------------------------------------------ numbers and options
@pytest.mark.parametrize(("item", "needle"), [
    ("ga.target_fitness=nan", "optimizer.target_fitness = nan: input should be a finite number"),
    ("ga.target_fitness=inf", "optimizer.target_fitness = inf: input should be a finite number"),
    ("ga.generations=99999999999999999999",
     "optimizer.generations = 99999999999999999999: must be in [1, 100000000]"),
])
def test_nonsense_numbers_are_refused(item, needle, tmp_path, capsys):
    refused(capsys, ["run", "onemax", "--set", item, "--out", str(tmp_path / "r")], needle)
    assert not (tmp_path / "r").exists()


def test_a_light_left_of_the_field_is_a_value_not_an_option(capsys):
    refused(capsys, ["behaviour", "B1B2", "--light", "-10,-10"],
            "--light -10,-10: outside the 640x480 field")
    code, out, err = evobots(capsys, "behaviour", "B1B2", "--light", "300,200", "-1.5,3")
    assert code == 2 and "--light -1.5,3: outside" in err
    code, out, err = evobots(capsys, "behaviour", "B1B2", "--light", "300,200", "200,100")
    assert code == 0 and out.count("light at") == 2, err


# ------------------------------------------------------------------------ unwritable folders
@pytest.fixture
def read_only(run: Path):
    """``run`` without its fitness.png, in a folder that takes no new files: immutable for
    root, mode 555 for anyone else."""
    (run / "fitness.png").unlink()
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(run)], capture_output=True).returncode:
            pytest.skip("chattr +i is not available here")
        yield run
        subprocess.run(["chattr", "-i", str(run)], check=True)
    else:
        run.chmod(0o555)
        yield run
        run.chmod(0o755)


def test_a_run_folder_that_takes_no_files_is_one_line(read_only, capsys):
    before = hashes(read_only)
    refused(capsys, ["resume", str(read_only)], f"{read_only}: cannot write in this folder")
    refused(capsys, ["plot", str(read_only)], f"{read_only / 'fitness.png'}: cannot write (")
    assert hashes(read_only) == before
    assert evobots(capsys, "show", read_only)[0] == 0  # reading needs no writing
