"""Seed 001's creatures end to end: evolution on both engines, DNA import, evaluation under
other settings, the cross-engine check and the Table 1 study.

Physics is kept short (1-2 s climbs of small populations): these check that every command
works on real engines and that the numbers mean what they say, not how well creatures climb.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from evobots import cli
from evobots.config import build_config
from evobots.runs import RunLoop
from evobots.runs.experiment import build_environment

pytest.importorskip("pybullet")

ELITE = Path(__file__).parent / "fixtures" / "elite_3genes.csv"
SMALL = ["--set", "ga.population=4", "--set", "ga.generations=2", "--set", "physics.seconds=1",
         "--set", "fitness.settle=0.5"]


def _run(capsys, *argv: str) -> str:
    code = cli.main(list(argv))
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


@pytest.fixture(scope="module")
def climb_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cc") / "cc"
    assert cli.main(["run", "creature-climb", "--seed", "1", "--out", str(out), "--quiet",
                     *SMALL]) == 0
    return out


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_an_evolved_climber_writes_its_outputs_on_either_engine(engine, climb_run, tmp_path,
                                                                 capsys):
    out = climb_run
    if engine != "mujoco":  # the shared run is MuJoCo's
        out = tmp_path / engine
        _run(capsys, "run", "creature-climb", "--seed", "1", "--out", str(out), "--quiet",
             *SMALL, "--set", f"physics.engine={engine}")
    best = json.loads((out / "best.json").read_text())
    assert best["fitness"] >= 0 and isinstance(best["info"]["labels"], list)
    for name in ("fitness.png", "champion.png", "replay.npz", "robot.json", "dna.csv"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "champion.mp4").exists() or (out / "champion.gif").exists()
    # The replay scores the champion exactly as its evaluation did.
    replay = np.load(out / "replay.npz", allow_pickle=False)
    meta = json.loads(str(replay["meta"]))
    assert meta["replayed"]["climb"] == pytest.approx(best["info"]["climb"], abs=1e-9)


def test_climb_is_the_ground_height_touched_after_the_settle(climb_run):
    """Fitness = the highest terrain under the root while touching it, after the settle."""
    runner = RunLoop.open(climb_run)
    env = runner.environment
    champ = runner.champion()
    [(traj, world, _)] = env.simulate(champ.genome[None], np.asarray(champ.key)[None])
    assert traj is not None and world is not None
    ground = world.terrain.ground_height(traj.root_pos[:, 0], traj.root_pos[:, 1])
    late = (traj.time >= env.settings.fitness.settle) & traj.body_contact
    expect = float(ground[late].max()) if late.any() else 0.0
    fitness, info = env.score(traj, world, [])
    assert info["climb"] == pytest.approx(expect, abs=1e-5)
    if "unstable" not in info["labels"]:
        assert fitness == pytest.approx(expect, abs=1e-5)
    # The mountain is really there: the spawn point sits on its foot, above the floor.
    assert world.terrain.ground_height(5.0, -4.0) > 0.1
    env.close()


def test_import_dna_makes_a_run_that_evaluate_scores_on_pybullet_compat(tmp_path, capsys):
    imp = tmp_path / "imp"
    text = _run(capsys, "import-dna", str(ELITE), "--out", str(imp), "--set", "physics.seconds=1")
    assert "imported 3 genes" in text
    genes = np.loadtxt(ELITE, delimiter=",", usecols=range(17))
    best = json.loads((imp / "best.json").read_text())
    assert np.allclose(np.asarray(best["genome"]), genes)
    first = _run(capsys, "evaluate", str(imp), "--engine", "pybullet", "--mode", "compat",
                 "--terrain", "flat")
    assert "pybullet, compat mode, flat terrain" in first
    assert "distance" in first
    # Compat mode on PyBullet is deterministic: the same DNA gives the same distance twice.
    second = _run(capsys, "evaluate", str(imp), "--engine", "pybullet", "--mode", "compat",
                  "--terrain", "flat")
    assert first == second
    # The DNA file itself can be evaluated, and scores as its imported run does.
    direct = _run(capsys, "evaluate", str(ELITE), "--set", "physics.seconds=1")
    again = _run(capsys, "evaluate", str(imp))
    # A CSV does not record its gene spec: evaluating one says which spec it assumed.
    assumed, *direct_lines = direct.splitlines()
    assert "assuming gene spec 1/4" in assumed and "--gene-spec" in assumed
    assert direct_lines[1:] == again.splitlines()[1:]
    # dna-csv export writes the framework's format back, value for value.
    out = tmp_path / "back.csv"
    _run(capsys, "export", str(imp), "--format", "dna-csv", "--out", str(out))
    assert np.array_equal(np.loadtxt(out, delimiter=",", usecols=range(17)), genes)


def test_exported_models_load_in_their_engines(climb_run, tmp_path, capsys):
    import mujoco
    import pybullet

    urdf = tmp_path / "c.urdf"
    _run(capsys, "export-model", str(climb_run), "--format", "urdf", "--out", str(urdf))
    robot = json.loads((climb_run / "robot.json").read_text())
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(urdf), physicsClientId=client)
        assert pybullet.getNumJoints(body, physicsClientId=client) == len(robot["links"]) - 1
    finally:
        pybullet.disconnect(client)
    xml = tmp_path / "c.xml"
    _run(capsys, "export-model", str(climb_run), "--format", "mjcf", "--out", str(xml))
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.nbody == len(robot["links"]) + 1


def test_crosscheck_prints_both_engines_and_flags_large_ratios(climb_run, capsys):
    text = _run(capsys, "crosscheck", str(climb_run))
    assert "mujoco (evolved) vs pybullet" in text
    data = json.loads((climb_run / "crosscheck.json").read_text())
    [row] = data["creatures"]
    ratio = row["ratio"]
    flagged = "engine-dependent" in row["labels"]
    assert flagged == (ratio is None or not 0.5 <= ratio <= 2.0)


def test_bad_dna_files_and_wrong_presets_get_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text(ELITE.read_text().splitlines()[0] + "\n0.1,0.2,oops\n")
    assert cli.main(["import-dna", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.csv" in err and "line 2" in err and "\n" not in err
    assert cli.main(["import-dna", str(ELITE), "--preset", "onemax",
                     "--out", str(tmp_path / "y")]) == 2
    assert "no creatures" in capsys.readouterr().err


def test_the_table1_study_writes_eight_rows_and_both_plots(tmp_path, capsys):
    out = tmp_path / "t1"
    _run(capsys, "sweep", "creature-table1", "--quick", "--seeds", "1", "--out", str(out))
    md = (out / "table.md").read_text().splitlines()
    assert md[2].startswith("| Population Size | Mutation Rate | Crossover Rate | "
                            "Average Best Fitness |")
    rows = md[4:]
    assert len(rows) == 8
    pairs = {tuple(r.split(" | ")[0:3]) for r in rows}
    assert {p[0].strip("| ") for p in pairs} == {"10", "20", "30", "40"}
    for name in ("fitness-vs-population.png", "fitness-vs-crossover-rate.png"):
        assert (out / name).stat().st_size > 5000
    table = list(csv.DictReader((out / "table.csv").open()))
    assert {(r["Population Size"], r["Mutation Rate"]) for r in table} == {
        ("10", "0.1"), ("20", "0.2"), ("30", "0.3"), ("40", "0.4")}


def test_damaged_dna_is_repaired_with_a_reason_and_scored():
    config, _ = build_config("creature-walk", ["physics.seconds=0.5"])
    env = build_environment(config)
    genome = env.initial_population(np.random.default_rng(0), 2)
    genome[0, :3] = [1.5, -0.2, 7.0]  # out of [0, 1): a hand-edited or corrupted DNA
    res = env.evaluate(genome, np.zeros((2, 3), dtype=np.int64))
    assert res.info is not None
    assert np.isfinite(res.fitness).all()
    assert any("clipped" in n.lower() or "range" in n.lower() for n in res.info[0]["notes"]), \
        res.info[0]["notes"]
    assert not res.info[1]["notes"]
    env.close()


@pytest.mark.parametrize("mode, kind, start_z", [("compat", "flat", 2.5),
                                                   ("compat", "framework-mountain", 1.0),
                                                   ("default", "flat", None)])
def test_compat_creatures_are_dropped_where_the_framework_drops_them(mode, kind, start_z):
    # run_creature resets every creature to (0, 0, 2.5) on its plane; the mountain runs
    # start it at (5, -4, 1). Default mode puts it just above the ground instead.
    config, _ = build_config("creature-walk", [f"physics.mode={mode}", "physics.seconds=0.2",
                                               f"terrain.kind='{kind}'"])
    env = build_environment(config)
    assert env.terrain().start_z == start_z
    config, _ = build_config("creature-walk", ["terrain.start_z=0.4"])
    assert build_environment(config).terrain().start_z == 0.4
    env.close()


def test_climb_counts_the_mountain_and_its_rocks_never_the_arena_walls():
    """A creature that reaches the arena's edge and leans on its 1 m wall has climbed
    nothing: the wall is no ground for ``climb`` (the labels still see it)."""
    from evobots.sim.terrain import TerrainSpec

    t = TerrainSpec(kind="mountain", arena=20.0, rocks=3).build(np.random.default_rng(0))
    x, y = np.array([10.02, 0.0]), np.array([0.0, 0.0])  # on the east wall; the peak
    with_walls, floor = t.ground_height(x, y), t.ground_height(x, y, walls=False)
    assert with_walls[0] == pytest.approx(1.0) and floor[0] < 0.01
    assert floor[1] == with_walls[1] == pytest.approx(5.0, rel=1e-3)
    rock = next(b for b in t.boxes if b.name.startswith("rock"))
    assert t.ground_height(rock.pos[0], rock.pos[1], walls=False) >= rock.top - 1e-12
