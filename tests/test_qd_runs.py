"""Maps of elites as runs: the quadruped map preset writes its archive, picture and QD history;
a map survives kill -9 and any worker count unchanged; every elite re-simulates to the score
it holds; and a map asked of an environment without measures says what to set."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from evobots.artifacts import ReplayMedia
from evobots.config import build_config
from evobots.runs import RunLoop
from evobots.runs.elites import elite_champion
from evobots.runs.experiment import build_environment

from .conftest import EVOBOTS, ROOT, read_history
from .test_runs import _wait_for_generation

LIGHT = ["--set", "optimizer.kind=map-elites", "--set", "environment.measures=['final-position']",
         "--set", "optimizer.population=40", "--set", "optimizer.cells=200", "--seed", "5"]


def archive(run_dir: Path) -> dict[str, np.ndarray]:
    with np.load(run_dir / "archive.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def same_archive(a: Path, b: Path) -> None:
    x, y = archive(a), archive(b)
    assert sorted(x) == sorted(y)
    for key in x:
        assert np.array_equal(x[key], y[key]), key


def test_the_quadruped_map_preset_writes_its_map_and_every_elite_scores_as_it_holds(
        run_cli, tmp_path):
    out = tmp_path / "map"
    r = run_cli("run", "quadruped-map-elites", "--quick", "--out", str(out), "--quiet",
                "--set", "run.gallery=3", "--set", "run.video=false")
    assert r.returncode == 0, r.stderr
    assert (out / "archive.png").stat().st_size > 10_000
    rows = read_history(out / "history.csv")
    assert [k for k in rows[0]][-3:] == ["coverage", "qd_score", "archive_size"]
    maps = archive(out)
    n = len(maps["fitness"])
    assert int(rows[-1]["archive_size"]) == n and float(rows[-1]["coverage"]) == n / 40
    assert np.isclose(float(rows[-1]["qd_score"]), maps["fitness"].sum())
    assert list(maps["measure_names"]) == [f"duty-factor.{leg}" for leg in
                                           ("FL", "FR", "RL", "RR")]
    assert maps["labels"].shape == (n, len(maps["label_names"])) and "airborne" in \
        maps["label_names"]
    assert ((maps["measures"] >= 0) & (maps["measures"] <= 1)).all()
    assert len(np.unique(maps["cell"])) == n
    # Each elite, re-simulated with its own key, scores what the map holds, in the cell
    # its measures say.
    config = RunLoop.open(out).config
    env = build_environment(config)
    picks = [(i, elite_champion(RunLoop.open(out).store, config.seed, env.space, elite=i))
             for i in (0, n // 2, n - 1)]
    res = env.evaluate(np.stack([c.genome for _, c in picks]),
                       np.stack([c.key for _, c in picks]))
    assert res.fitness.tolist() == [c.fitness for _, c in picks]
    rows_of = [int(np.flatnonzero(maps["cell"] == c.info["cell"])[0]) for _, c in picks]
    assert np.array_equal(res.measures, maps["measures"][rows_of])
    shown = run_cli("show", str(out))
    assert f"map:          {n} elites in 40 cells" in shown.stdout
    # The gallery: three different elites replayed as stills (the first two filmed where the
    # run films, see below); the report shows the map, the gallery and the labelled share.
    stills = sorted((out / "elites").glob("elite-*.png"))
    assert len(stills) == min(3, (n + 1) // 2) and (out / "elites" / "elite-0.png").exists()
    media = [o for o in env.elite_outputs(tmp_path / "g", picks, videos=2)
             if isinstance(o, ReplayMedia)]
    assert [m.video for m in media] == [True, True, False]
    assert all(m.replay.exists() and m.basename.startswith("elites/") for m in media)
    r = run_cli("report", str(out), "--out", str(tmp_path / "report.html"))
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "report.html").read_text()
    assert "Map of elites" in page and 'id="archive"' in page and page.count('class="elite"') \
        == len(stills) and f"of {n} elites carry labels" in page


def test_a_map_killed_at_any_moment_resumes_to_the_same_map(run_cli, tmp_path):
    sets = [*LIGHT, "--set", "optimizer.generations=70"]
    ref = tmp_path / "ref"
    assert run_cli("run", "light-seeker-fixed", *sets, "--out", str(ref),
                   "--quiet").returncode == 0
    for target in (30,):
        run = tmp_path / f"killed{target}"
        proc = subprocess.Popen([*EVOBOTS, "run", "light-seeker-fixed", *sets, "--out",
                                 str(run), "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        _wait_for_generation(run, target, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert not (run / "archive.npz").exists() and len(read_history(run / "history.csv")) < 70
        r = run_cli("resume", str(run), "--quiet")
        assert r.returncode == 0, r.stderr
        assert read_history(run / "history.csv") == read_history(ref / "history.csv")
        same_archive(run, ref)


def test_one_and_two_workers_make_the_same_map(run_cli, tmp_path):
    for w in (1, 2):
        r = run_cli("run", "light-seeker-fixed", *LIGHT, "--set", "optimizer.generations=15",
                    "--workers", str(w), "--out", str(tmp_path / f"w{w}"), "--quiet")
        assert r.returncode == 0, r.stderr
    same_archive(tmp_path / "w1", tmp_path / "w2")
    assert read_history(tmp_path / "w1" / "history.csv") == read_history(
        tmp_path / "w2" / "history.csv")


@pytest.mark.parametrize("sets, message", [
    (["optimizer.kind=map-elites"],
     "optimizer.kind = 'map-elites' maps behaviour: set environment.measures to some of "
     "quadruped's measures (duty-factor, final-xy, heading, body-height)"),
    (["optimizer.kind=map-elites", "environment.measures=['speed']"],
     "environment.measures: quadruped computes no measure 'speed'"),
    (["optimizer.kind=map-elites", "environment.measures=['final-xy']",
      "optimizer.ranges=[[0, 1]]"],
     "optimizer.ranges: 1 ranges for 2 measure dimensions (final-xy.x, final-xy.y)"),
])
def test_a_map_without_its_measures_says_what_to_set(run_cli, tmp_path, sets, message):
    args = [a for s in sets for a in ("--set", s)]
    r = run_cli("run", "quadruped-sine", *args, "--out", str(tmp_path / "x"), "--quiet")
    assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "x").exists()


def test_replay_elite_names_the_map_it_lacks(run_cli, tmp_path):
    out = tmp_path / "ga"
    assert run_cli("run", "quadruped-sine", "--quick", "--out", str(out), "--quiet",
                   "--set", "run.video=false").returncode == 0
    r = run_cli("replay", str(out), "--elite", "0", "--video", str(tmp_path / "e.mp4"))
    assert r.returncode == 2 and "no archive.npz" in r.stderr


def test_sets_of_measures_reach_the_environment():
    config, _ = build_config("quadruped-map-elites",
                             ["environment.measures=['heading', 'body-height']"], quick=True)
    env = build_environment(config)
    names, ranges = env.measure_space()
    assert names == ["heading", "body-height"] and ranges.shape == (2, 2)


def test_a_sweep_of_maps_compares_their_coverage_and_qd_score(run_cli, tmp_path):
    spec = tmp_path / "maps.toml"
    spec.write_text('base = "light-seeker-fixed"\nseeds = 2\nname = "e{emitters}-{seed:02d}"\n'
                    'metrics = ["best", "coverage", "qd_score"]\n[set]\n'
                    '"optimizer.kind" = "map-elites"\n'
                    '"environment.measures" = ["final-position"]\n'
                    '"optimizer.population" = 20\n"optimizer.generations" = 8\n'
                    '"optimizer.cells" = 50\n[grid]\n'
                    '"optimizer.emitters" = [2, 4]\n')
    out = tmp_path / "sweep"
    r = run_cli("sweep", str(spec), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    r = run_cli("report", str(out))
    assert r.returncode == 0, r.stderr
    page = (out / "report.html").read_text()
    assert "coverage" in page and "qd_score" in page
    best = [json.loads(p.read_text()) for p in out.glob("*/best.json")]
    assert len(best) == 4 and all(0 < b["coverage"] <= 1 and b["archive_size"] >= 1
                                  for b in best)
