"""Variable worlds (seed 001, 6.2; seed 000's moving light in 3-D): a terrain's random
family, worlds varied per generation or per evaluation from the key, held-out worlds, the
generalisation score and its sweep."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from evobots.config import build_config
from evobots.keys import eval_keys
from evobots.problem import environment_for
from evobots.sim.terrain import TerrainSpec
from evobots.sim.terrain_family import TerrainFamily, draw, held_out

from .conftest import read_history

SHORT = ["physics.seconds=1.0"]


def quadruped(*sets: str):
    return environment_for(build_config("quadruped-sine", [*SHORT, *sets])[0])


def test_a_draw_is_a_pure_function_of_the_generator_and_stays_in_the_family():
    fam = TerrainFamily(friction=(0.5, 0.7), rise=(0.01, 0.02), boxes=(5, 8),
                        box_height=(0.05, 0.06))
    for kind in ("stairs", "room", "flat"):
        a = [draw(TerrainSpec(kind=kind), fam, np.random.default_rng(s)) for s in range(20)]
        b = [draw(TerrainSpec(kind=kind), fam, np.random.default_rng(s)) for s in range(20)]
        assert a == b
        assert all(0.5 <= t.friction <= 0.7 for t in a) and len({t.friction for t in a}) == 20
    stairs = [draw(TerrainSpec(kind="stairs"), fam, np.random.default_rng(s)) for s in range(20)]
    first = [t.boxes[0].top for t in stairs]  # the first step's height is its rise
    assert min(first) >= 0.01 and max(first) <= 0.02 and len(set(first)) == 20
    rooms = [draw(TerrainSpec(kind="room"), fam, np.random.default_rng(s)) for s in range(20)]
    walls = len(TerrainSpec(kind="room", boxes=0).build(np.random.default_rng(0)).boxes)
    counts = {len(t.boxes) - walls for t in rooms}
    assert counts <= {5, 6, 7, 8} and len(counts) > 1
    tall = max(b.top for t in rooms for b in t.boxes if b.name.startswith("box"))
    assert tall <= 0.06 + 1e-12
    # Held-out worlds are the same whoever asks, and none of them is a training draw.
    assert held_out(TerrainSpec(kind="room"), fam, 3) == held_out(TerrainSpec(kind="room"),
                                                                  fam, 3)


def test_per_generation_worlds_are_shared_in_a_generation_and_per_evaluation_its_own():
    gen = quadruped("terrain.kind=stairs", "terrain.vary=per-generation")
    k = eval_keys(0, 4, 3)
    assert gen.terrain(k[0]) == gen.terrain(k[2])
    assert gen.terrain(k[0]) != gen.terrain(eval_keys(0, 5, 1)[0])
    assert gen.terrain(k[0]) != gen.terrain(eval_keys(1, 4, 1)[0])  # another run's
    ev = quadruped("terrain.kind=stairs", "terrain.vary=per-evaluation")
    assert len({ev.terrain(key).name for key in k}) == 3
    assert gen.dynamic and ev.dynamic and not quadruped().dynamic  # survivors re-scored
    # The same genome walks differently on each evaluation's world; any split of the batch
    # scores each row the same.
    genome = ev.space.sample(np.random.default_rng(2), 1).repeat(3, axis=0)
    walked = [i["displacement"] for i in ev.evaluate(genome, k).info]
    assert len({tuple(d) for d in walked}) == 3
    assert [i["displacement"] for i in ev.evaluate(genome[1:], k[1:]).info] == walked[1:]


def test_a_worlds_friction_reaches_the_engines_and_the_walk():
    env = quadruped("terrain.kind=flat", "terrain.vary=per-evaluation",
                    "terrain.family.friction=[0.2, 0.2]")
    t = env.terrain(eval_keys(0, 0, 1)[0])
    assert t.friction == pytest.approx(0.2)
    plain = quadruped()
    slippery = env.world(eval_keys(0, 0, 1)[0]).model
    grippy = plain.world().model
    feet = [i for i in range(grippy.ngeom) if grippy.geom_priority[i] == 1]
    assert np.allclose(slippery.geom_friction[feet, 0], 0.2 * grippy.geom_friction[feet, 0])
    mjcf = plain.backend.export(plain.plan, t, plain.physics, "mjcf")
    assert mujoco.MjModel.from_xml_string(mjcf).geom_friction[feet, 0] == pytest.approx(
        slippery.geom_friction[feet, 0])
    genome = plain.space.sample(np.random.default_rng(5), 1)
    key = eval_keys(0, 0, 1)
    assert (env.evaluate(genome, key).info[0]["displacement"]
            != plain.evaluate(genome, key).info[0]["displacement"])


def test_a_varied_run_is_the_same_on_one_worker_or_two_and_records_its_held_out_test(
        tmp_path):
    from evobots.cli import main

    sets = ["--set", "terrain.kind=room", "--set", "terrain.vary=per-generation",
            "--set", "terrain.test_terrains=3", "--set", "run.video=false",
            "--set", "physics.seconds=0.5", "--set", "optimizer.population=4"]
    for name, workers in (("one", "1"), ("two", "2")):
        assert main(["run", "quadruped-sine", "--quick", *sets, "--workers", workers,
                     "--out", str(tmp_path / name), "--quiet"]) == 0
    assert read_history(tmp_path / "one" / "history.csv") == read_history(
        tmp_path / "two" / "history.csv")
    test = json.loads((tmp_path / "one" / "best.json").read_text())["test"]
    assert test["terrains"] == 3 and len(test["fitness"]) == 3 and test["family"] == "room"
    assert test["worst"] == min(test["fitness"])
    assert test["mean"] == pytest.approx(np.mean(test["fitness"]))
    assert test["ci95"][0] <= test["mean"] <= test["ci95"][1]


@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    from evobots.cli import main

    out = tmp_path_factory.mktemp("worlds")
    for seed in (0, 1):
        assert main(["run", "quadruped-sine", "--quick", "--out", str(out / f"s{seed}"),
                     "--quiet", "--seed", str(seed), "--set", "run.video=false",
                     "--set", "physics.seconds=1.0"]) == 0
    return out


def test_evaluate_scores_a_champion_on_held_out_worlds(run_cli, walker):
    r = run_cli("evaluate", str(walker / "s0"), "--terrains", "4", "--family", "stairs")
    assert r.returncode == 0, r.stderr
    data = json.loads((walker / "s0" / "generalisation.json").read_text())
    assert data["family"] == "stairs" and len(data["fitness"]) == 4
    assert all(w.startswith("stairs friction=") for w in data["worlds"])
    assert f"mean {data['mean']:.4g}" in r.stdout and f"worst {data['worst']:.4g}" in r.stdout
    # Every run meets the same worlds; a world the champion walked flat is not one of them.
    assert run_cli("evaluate", str(walker / "s1"), "--terrains", "4", "--family",
                   "stairs").returncode == 0
    other = json.loads((walker / "s1" / "generalisation.json").read_text())
    assert other["worlds"] == data["worlds"] and other["fitness"] != data["fitness"]
    flat = json.loads((walker / "s0" / "best.json").read_text())["fitness"]
    assert data["fitness"] != [flat] * 4


@pytest.mark.parametrize(("args", "says"), [
    (["--terrains", "3", "--family", "mountain"], "--family mountain: the quadruped"),
    (["--terrains", "3", "--set", "terrain.family.rise=[0.05, 0.01]"],
     "terrain.family.rise = [0.05, 0.01]"),
    (["--terrains", "3", "--mode", "compat"], "--mode: with --terrains"),
    (["--family", "stairs"], "--family: held-out worlds are asked for with --terrains"),
    (["--terrains", "0"], "--terrains"),
])
def test_evaluate_refuses_bad_input_in_one_line(run_cli, walker, args, says):
    r = run_cli("evaluate", str(walker / "s0"), *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and says in r.stderr, r.stderr


@pytest.mark.parametrize(("preset", "sets", "says"), [
    ("quadruped-sine", ["terrain.kind=room", "terrain.vary=per-evaluation",
                        "terrain.layout=individual"], "terrain.layout = 'individual'"),
    ("quadruped-sine", ["terrain.vary=sometimes"], "terrain.vary"),
    ("quadruped-sine", ["terrain.family.friction=[0, 1]"], "terrain.family.friction"),
    ("creature-climb-compat", ["terrain.vary=per-generation"],
     "terrain.vary = 'per-generation': the framework's own arena"),
])
def test_bad_variation_settings_are_refused_in_one_line(run_cli, tmp_path, preset, sets,
                                                        says):
    r = run_cli("run", preset, "--quick", "--out", str(tmp_path / "r"),
                *[a for s in sets for a in ("--set", s)])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and says in r.stderr, r.stderr
    assert not (tmp_path / "r" / "best.json").exists()


def test_a_creatures_mountain_varies_its_peak_and_spread():
    env = environment_for(build_config("creature-climb", [
        "terrain.vary=per-evaluation", "physics.seconds=0.5"])[0])
    worlds = [env.terrain(k) for k in eval_keys(0, 1, 3)]
    peaks = {max(t.heightfield.heights) for t in worlds}
    assert len(peaks) == 3 and all(3.0 <= p <= 6.0 for p in peaks)
    genome = env.initial_population(np.random.default_rng(0), 1)
    res = env.evaluate_on(genome[0], eval_keys(0, 1, 1)[0], worlds)
    assert len(res.fitness) == 3


def test_the_variable_worlds_sweep_tables_the_held_out_scores(tmp_path):
    from .cli_helpers import quick_sweep_table

    heads, rows = quick_sweep_table("variable-worlds", tmp_path / "sw")
    assert "Held-out worst (mean)" in heads
    assert [r[0] for r in rows] == ["none", "per-generation", "per-evaluation"]
    assert all(r[heads.index("Held-out (mean)")] not in ("-", "nan") for r in rows)
