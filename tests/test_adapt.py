"""Damage and recovery: damage specs change the body plan as data and the robot in both
engines; Intelligent Trial and Error finds a working elite in a few trials where the intact
best fails; ``evobots adapt`` prints its trials and writes adapt.json and the recovered gait."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evobots.algorithms.trial_and_error import IntelligentTrialAndError, TrialSettings
from evobots.config import build_config
from evobots.environments.quadruped import Quadruped
from evobots.errors import UserError
from evobots.robots.quadruped import QuadrupedOptions, quadruped_plan
from evobots.runs.experiment import build_environment
from evobots.sim import damage as harm
from evobots.sim.mujoco.build import ctrl_maps

from . import gl

PLAN = quadruped_plan(QuadrupedOptions())


def damaged(spec: str):
    return harm.apply(PLAN, Quadruped.damages(spec, PLAN))


@pytest.mark.parametrize("spec, message", [
    ("missing:XX", "missing:XX: no leg 'XX' (the robot's: FL, FR, RL, RR)"),
    ("locked:elbow", "locked:elbow: no servo on joint 'elbow'"),
    ("weak:FL_hip", "give the torque left, as weak:FL_hip=0.3"),
    ("weak:FL_hip=1.5", "the torque fraction must be in (0, 1]"),
    ("friction=ice", "friction=ice: 'ice' is not a number"),
    ("broken", "'broken': not a damage"),
])
def test_a_bad_damage_spec_is_one_line_naming_what_the_robot_has(spec, message):
    with pytest.raises(UserError) as err:
        Quadruped.damages(spec, PLAN)
    assert str(err.value).startswith("damage.spec: ") and message in str(err.value)


def test_each_damage_changes_the_plan_as_data_and_nothing_else():
    locked = damaged("locked:FL_knee")
    mid, half = ctrl_maps(locked)
    k = [a.joint for a in locked.actuators].index("FL_knee")
    assert half[k] == 0 and mid[k] == PLAN.joint("FL_knee").mid
    assert np.count_nonzero(half == 0) == 1
    weak = damaged("weak:RR_hip=0.3")
    torques = {a.joint: a.torque_limit for a in weak.actuators}
    assert torques["RR_hip"] == pytest.approx(0.3 * PLAN.actuators[0].torque_limit)
    assert torques["FL_hip"] == PLAN.actuators[0].torque_limit
    short = damaged("short:FR")
    assert short.link("FR_shin").mass == PLAN.link("FR_shin").mass / 2
    foot = [g for g in short.link("FR_shin").geoms if g.name == "FR_foot"][0]
    assert foot.pos[2] == pytest.approx(PLAN.link("FR_shin").geoms[1].pos[2] / 2)
    missing = damaged("missing:FL")
    stump = missing.link("FL_shin")
    assert [g.kind for g in stump.geoms] == ["sphere"] and stump.mass < 0.01
    assert len(missing.actuators) == len(PLAN.actuators)  # the controller is unchanged
    slippery = damaged("friction=0.3")
    assert {g.friction for lk in slippery.links for g in lk.geoms} == {0.3}
    assert damaged("spine-locked").actuators[-1].locked
    assert damaged("missing:FL,weak:RR_hip=0.3").meta["damage"] == "missing:FL,weak:RR_hip=0.3"


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_a_locked_servo_holds_its_joint_on_either_engine(engine):
    if engine == "pybullet":
        pytest.importorskip("pybullet", reason="needs the pybullet extra")
    spreads = {}
    for spec in (None, "locked:FL_knee"):
        sets = ["physics.seconds=1.5", f"physics.engine='{engine}'"]
        if spec:
            sets.append(f"damage.spec='{spec}'")
        env = build_environment(build_config("quadruped-sine-ga", sets)[0])
        g = env.space.sample(np.random.default_rng(4), 4)
        traj = env.simulate(g, np.zeros((4, 3), dtype=np.int64))
        column = env.controller_io().inputs.index("FL_knee_angle")
        spreads[spec] = max(float(np.std(t.sensors[:, column])) for t in traj)
        env.close()
    assert spreads["locked:FL_knee"] < 0.1 * spreads[None], spreads


def test_missing_leg_takes_the_foot_off_the_ground_time():
    env = build_environment(build_config("quadruped-sine-ga", [
        "physics.seconds=2", "damage.spec='missing:FL'",
        "environment.measures=['duty-factor']"])[0])
    whole = build_environment(build_config("quadruped-sine-ga", [
        "physics.seconds=2", "environment.measures=['duty-factor']"])[0])
    g = env.space.sample(np.random.default_rng(1), 6)
    keys = np.zeros((6, 3), dtype=np.int64)
    cut, intact = env.evaluate(g, keys).measures, whole.evaluate(g, keys).measures
    # The stump at the knee touches the ground far less than the foot did.
    assert cut[:, 0].mean() < 0.5 * intact[:, 0].mean()


def synthetic_map(n: int = 60):
    """A 1-D map: intact fitness rises with x; the damage breaks every gait below x = 0.7."""
    x = np.linspace(0, 1, n)[:, None]
    intact = 10 + 20 * x[:, 0]
    hurt = np.where(x[:, 0] < 0.7, 1.0, intact * 0.6)
    return x, intact, hurt


def test_trial_and_error_leaves_the_broken_region_after_a_few_trials():
    x, intact, hurt = synthetic_map()
    ite = IntelligentTrialAndError(x, intact, TrialSettings(trials=30))
    while ite.stop_reason() is None:
        row = ite.ask()
        ite.tell(row, float(hurt[row]))
    assert ite.stop_reason() == "alpha" and len(ite.tried) <= 10
    row, value = ite.best()
    # The first try is the intact best (which still works here, at 60%); a map whose best
    # is broken is searched beyond it.
    assert value >= 0.9 * hurt.max() * 0.9
    flipped = IntelligentTrialAndError(x, intact, TrialSettings(trials=30))
    broken = np.where(x[:, 0] > 0.6, 0.0, intact * 0.8)
    while flipped.stop_reason() is None:
        r = flipped.ask()
        flipped.tell(r, float(broken[r]))
    # It began at the map's best, found it broken, and left the broken region at once for
    # a gait 70% as fast as the best that still works (one trial at zero lowers the whole
    # 1-D map's expectation, which is what the paper's length scale of 0.4 does here).
    assert x[flipped.tried[0], 0] == 1.0 and x[flipped.best()[0], 0] <= 0.6
    assert flipped.best()[1] >= 0.6 * broken.max() and len(flipped.tried) <= 5


def test_one_bad_trial_lowers_the_elites_that_behave_like_it():
    x, intact, _ = synthetic_map()
    ite = IntelligentTrialAndError(x, intact)
    before = ite.posterior()[0]
    ite.tell(len(x) - 1, 0.0)
    after = ite.posterior()[0]
    near, far = len(x) - 3, 0
    drop_near, drop_far = before[near] - after[near], before[far] - after[far]
    assert drop_near > 20 and 0 <= drop_far < 0.1 * drop_near


@pytest.fixture(scope="module")
def quick_map(tmp_path_factory):
    from evobots.cli import main

    out = tmp_path_factory.mktemp("map") / "run"
    assert main(["run", "quadruped-map-elites", "--quick", "--out", str(out), "--quiet",
                 "--set", "run.video=false", "--set", "run.gallery=0"]) == 0
    return out


def test_adapt_prints_its_trials_and_writes_the_recovery(run_cli, quick_map, tmp_path):
    gl.require()  # the recovered gait's still and video
    out = tmp_path / "adapt"
    r = run_cli("adapt", str(quick_map), "--damage", "missing:FL", "--trials", "4", "--out",
                str(out))
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("trial ")]
    data = json.loads((out / "adapt.json").read_text())
    assert 1 <= len(lines) == len(data["trials"]) <= 4
    assert data["damage"] == "missing:FL" and data["stop_reason"] in ("alpha", "trials")
    assert data["best"]["measured"] == max(t["measured"] for t in data["trials"])
    for name in ("adapt.png", "recovered.png", "recovered.mp4", "recovered.npz"):
        assert (out / name).stat().st_size > 1000, name
    from evobots.sim.replay import Replay

    replay = Replay.load(out / "recovered.npz")
    assert [g.kind for g in replay.plan.link("FL_shin").geoms] == ["sphere"]


def test_adapt_refuses_what_it_cannot_do_in_one_line(run_cli, quick_map, tmp_path):
    r = run_cli("adapt", str(quick_map), "--damage", "missing:XX")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "--damage missing:XX: no leg 'XX'" in r.stderr
    ga = tmp_path / "ga"
    assert run_cli("run", "onemax", "--quick", "--out", str(ga), "--quiet").returncode == 0
    r = run_cli("adapt", str(ga), "--damage", "missing:FL")
    assert r.returncode == 2 and "no archive.npz" in r.stderr
    for flag, value in (("--alpha", "1.5"), ("--alpha", "nan"), ("--length-scale", "0")):
        r = run_cli("adapt", str(quick_map), "--damage", "missing:FL", flag, value)
        assert r.returncode == 2 and r.stderr.count("\n") == 1
        assert f"argument {flag}: {value}: must be in" in r.stderr
