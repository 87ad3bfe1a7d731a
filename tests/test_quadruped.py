"""Quadruped evaluation: fitness, cheat labels, unstable physics, determinism, the CLI acceptance.

Short simulated times and a handful of individuals keep these quick; speed itself is measured
by benchmarks/sim_throughput.py (smoke-tested here), never asserted.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from evobots.config import build_config
from evobots.controllers.base import Constant, Schedule
from evobots.controllers.sine import FeedbackSine, SineGait
from evobots.errors import UserError
from evobots.evaluation.pool import ProcessPool
from evobots.problem import eval_keys
from evobots.runs.experiment import build_environment
from evobots.sim.backend import Trajectory
from evobots.sim.labels import LABELS, LabelThresholds, label
from evobots.sim.plan import BodyPlan
from evobots.sim.replay import Replay

from . import gl
from .conftest import ROOT, evolve, make_task

J = 9
# Any direction counts (the stairs preset's scoring) on flat ground.
ANY_DIRECTION = ["terrain.kind='flat'"]


def task_for(*sets: str, preset: str = "quadruped-sine", seed: int = 0):
    return make_task(preset, *sets, seed=seed)


class SensorConstant(Constant):
    """Constant targets through the closed-loop path (it claims to read the sensors)."""

    reads_sensors = True


# ------------------------------------------------------------------------------ labels
def trajectory(n: int = 101, dt: float = 0.02, **over) -> Trajectory:
    """A calm standing trajectory; keyword arguments replace fields."""
    base: dict[str, Any] = dict(
        time=np.arange(n) * dt, root_pos=np.tile([0.0, 0.0, 0.12], (n, 1)), up_z=np.ones(n),
        foot_contact=np.ones((n, 4), dtype=bool), body_contact=np.zeros(n, dtype=bool),
        cheat=np.zeros(n, dtype=bool), targets=np.zeros((n - 1, J)),
        joint_speed=np.full(n, 0.5), root_speed=np.full(n, 0.1),
        sensors=np.zeros((n, 14)))
    base.update(over)
    return Trajectory(**base)


def test_labels_from_made_up_trajectories():
    th = LabelThresholds()
    assert label(trajectory(), 0.02) == []
    n = 101
    tilt = np.ones(n)
    tilt[60:] = np.cos(np.radians(70))
    assert label(trajectory(up_z=tilt), 0.02) == ["fell"]
    cheat = np.zeros(n, dtype=bool)
    cheat[80] = True
    assert label(trajectory(cheat=cheat), 0.02) == ["back-contact"]
    air = np.ones((n, 4), dtype=bool)
    air[:30] = False  # 30 % of the time no foot down and nothing else either: a jump
    assert label(trajectory(foot_contact=air), 0.02) == ["airborne"]
    knees = np.zeros(n, dtype=bool)
    knees[:30] = True  # the same 30 % without feet, but kneeling: not in the air
    assert label(trajectory(foot_contact=air, body_contact=knees), 0.02) == ["crawling"]
    knees[:] = True  # dragging the belly while the feet walk is crawling too
    assert label(trajectory(body_contact=knees), 0.02) == ["crawling"]
    short = np.ones((n, 4), dtype=bool)
    short[:15] = False  # 15 % in the air: a bounce, under the 20 % threshold
    assert label(trajectory(foot_contact=short), 0.02) == []
    slide = np.linspace([0.0, 0.0, 0.12], [0.5, 0.0, 0.12], n)
    assert label(trajectory(root_pos=slide), 0.02) == ["sliding"]
    stepping = np.ones((n, 4), dtype=bool)
    stepping[::3, :2] = False  # the same displacement while lifting feet is walking
    assert label(trajectory(root_pos=slide, foot_contact=stepping), 0.02) == []
    t = np.arange(n - 1) * 0.02
    buzz = np.zeros((n - 1, J))
    buzz[:, 0] = np.sign(np.sin(2 * np.pi * 12.5 * t + 0.1))  # 12.5 Hz square wave
    assert label(trajectory(targets=buzz), 0.02) == ["vibrating"]
    slow = buzz.copy()
    slow[:, 0] = np.sin(2 * np.pi * 1.0 * t)
    assert label(trajectory(targets=slow), 0.02) == []
    assert label(trajectory(root_speed=np.full(n, th.max_speed * 2)), 0.02) == ["unstable"]
    assert label(trajectory(diverged=True), 0.02) == ["unstable"]
    nan = np.tile([0.0, 0.0, 0.12], (n, 1))
    nan[50] = np.nan
    assert "unstable" in label(trajectory(root_pos=nan), 0.02)
    assert set(LABELS) == {"fell", "back-contact", "airborne", "crawling", "sliding", "vibrating",
                           "unstable"}


def test_fitness_is_distance_or_speed_optionally_along_a_heading():
    task = task_for("fitness.measure='distance'", *ANY_DIRECTION, preset="quadruped-sine-stairs")
    n = 351
    walk = np.linspace([0.0, 0.0, 0.12], [-0.3, 0.4, 0.12], n)
    fit, info = task.score(trajectory(n=n, root_pos=walk, foot_contact=np.eye(4, dtype=bool)[
        np.arange(n) % 4]))
    assert fit == pytest.approx(0.5) and info["distance"] == pytest.approx(0.5)
    speed = task_for("fitness.measure='speed'", preset="quadruped-sine-stairs")
    assert speed.score(trajectory(n=n, root_pos=walk))[0] == pytest.approx(100 * 0.5 / 7.0)
    ahead = task_for("fitness.measure='distance'", "fitness.heading_deg=90")
    assert ahead.score(trajectory(n=n, root_pos=walk))[0] == pytest.approx(0.4)
    assert task_for("fitness.heading_deg=0").score(trajectory(n=n, root_pos=walk))[0] == 0.0


# ------------------------------------------------------------------------------ simulation
def test_tipping_onto_the_back_scores_0_with_fell_and_back_contact():
    # Three poses held in turn from 0.1, 0.3 and 0.6 s (joint order: FL hip, knee, FR hip,
    # knee, RL..., RR..., spine): a crouch, a twisting kick and a roll. The symmetric robot
    # is hard to tip; this is one of the random three-pose schedules that did.
    poses = np.array([[0, -1, -1, 1, 0, 0, 0, 1, 0],
                      [-1, 1, -1, -1, 1, 0, -1, -1, 0],
                      [1, 0, 1, -1, -1, 1, 1, -1, -1]], dtype=float)

    def tip(t: float) -> np.ndarray:
        k = int(np.searchsorted([0.1, 0.3, 0.6], t, side="right")) - 1
        return np.zeros(J) if k < 0 else poses[k]

    # Servos stronger than the thesis robot's (5 N·m) so that one kick rolls it over.
    strong = ["robot.stall_torque=5", "robot.no_load_speed=20", "robot.kp=30",
              "physics.seconds=2", *ANY_DIRECTION]
    task = task_for(*strong, preset="quadruped-sine-stairs")
    res = task.evaluate_controller(Schedule(tip, J))
    info = res.info[0]
    assert {"fell", "back-contact"} <= set(info["labels"]) and info["min_up"] < -0.9
    assert res.fitness[0] == 0.0 and info["zeroed"] and info["distance"] > 0.01
    # Without the anti-cheat rule the same fall would score its distance.
    lax = task_for(*strong, "fitness.zero_on=[]", preset="quadruped-sine-stairs")
    assert lax.evaluate_controller(Schedule(tip, J)).fitness[0] == pytest.approx(
        100 * info["distance"] / 2.0, rel=1e-3)


def test_kneeling_is_crawling_not_airborne_and_floating_is_airborne():
    """Contacts as the engine sees them: folded legs put the knee servos on the ground (feet
    up, yet not in the air); with gravity off the dropped robot never lands."""
    from evobots.robots.quadruped import quadruped_plan
    from evobots.sim.backend import PhysicsOptions
    from evobots.sim.terrain import Terrain

    task = task_for("physics.seconds=1")
    # Hips swung so that the fully bent knees point down and the shins up: front hips
    # forward (-1), rear hips back (+1), every knee at +1 (most bent).
    targets = np.array([[0] * J, [-1, 1, -1, 1, 1, 1, 1, 1, 0]], dtype=float)
    res = task.evaluate_controller(Constant(targets))
    stand, knelt = res.info
    assert stand["labels"] == [] and stand["no_foot_fraction"] == 0.0
    assert stand["body_contact_fraction"] == 0.0
    assert "crawling" in knelt["labels"] and "airborne" not in knelt["labels"]
    assert knelt["no_foot_fraction"] > 0.5 and knelt["body_contact_fraction"] > 0.5
    assert knelt["airborne_fraction"] < 0.15  # only the drop while the legs fold

    world = task.backend.compile(quadruped_plan(), Terrain("flat"),
                                 PhysicsOptions(gravity=0.0, settle=0.1))
    floating = task.backend.simulate(world, Constant(np.zeros((1, J))), 1.0)[0]
    _, info = task.score(floating)
    assert "airborne" in info["labels"] and "crawling" not in info["labels"]
    assert info["airborne_fraction"] == info["no_foot_fraction"] == 1.0


@pytest.mark.parametrize("make", [Constant, SensorConstant], ids=["open-loop", "closed-loop"])
def test_huge_targets_under_wild_physics_are_labelled_unstable(make, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo's default warning handler writes MUJOCO_LOG.TXT here
    # No target clamping and a 1000 N·m servo that turns at up to 1000 rad/s.
    wild = task_for("physics.clamp_ctrl=false", "robot.kp=1000", "robot.stall_torque=1000",
                    "robot.no_load_speed=1000", "physics.seconds=1")
    targets = np.zeros((3, J))
    targets[1] = 1e6
    targets[2, ::2] = -1e6
    assert not wild.world().unstable_start  # the robot stands; the targets do the damage
    res = wild.evaluate_controller(make(targets))
    assert np.isfinite(res.fitness).all()
    labels = [i["labels"] for i in res.info]
    assert "unstable" not in labels[0]  # its neighbour in the batch is unharmed
    assert "unstable" in labels[1] and "unstable" in labels[2]
    assert res.fitness[1] == res.fitness[2] == 0.0
    json.dumps(res.info)  # finite, JSON-friendly details even after a blow-up
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_mujoco_warnings_go_to_stderr_not_to_a_log_file(tmp_path, monkeypatch, capfd):
    import evobots.sim.mujoco  # noqa: F401 - importing the backend routes the warnings

    monkeypatch.chdir(tmp_path)
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    d = mujoco.MjData(m)
    d.qvel[:] = 1e12  # "Nan, Inf or huge value in QVEL": a warning, outside any run
    mujoco.mj_step(m, d)
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1
    out, err = capfd.readouterr()
    assert "MuJoCo warning" in err and "QVEL" in err and out == ""
    assert list(tmp_path.iterdir()) == []


def test_a_run_whose_individuals_blow_up_still_finishes():
    sets = ["robot.kp=1e7", "robot.stall_torque=1000", "robot.no_load_speed=1000",
            "physics.seconds=0.3", "ga.population=4", "ga.generations=2"]
    ga = evolve("quadruped-sine-ga", sets, seed=1)
    assert ga.done and ga.best_fitness == 0.0
    task = task_for(*sets, preset="quadruped-sine-ga")
    assert task.world().unstable_start  # here even standing still explodes
    res = task.evaluate(task.space.sample(np.random.default_rng(0), 4), eval_keys(1, 3, 4))
    assert all("unstable" in i["labels"] for i in res.info)


def test_open_loop_closed_loop_and_replay_are_the_same_simulation():
    task = task_for("physics.seconds=1")
    genomes = task.space.sample(np.random.default_rng(4), 3)
    keys = eval_keys(0, 1, 3)
    rollout = task.simulate(genomes, keys)
    sine = task.controller(genomes)
    assert isinstance(sine, SineGait)
    batch = task.simulate(genomes, keys, FeedbackSine(sine, np.zeros((3, J, 14))))
    for a, b in zip(rollout, batch, strict=True):
        assert np.array_equal(a.root_pos, b.root_pos) and np.array_equal(a.sensors, b.sensors)
    poses, replayed = task.backend.record(task.world(), task.controller(genomes[:1]), 1.0, 30)
    assert np.array_equal(replayed.root_pos, rollout[0].root_pos)
    assert poses.pos.shape == (30, len(task.plan.links), 3)
    assert poses.quat.shape == (30, len(task.plan.links), 4)
    # Feedback from the sensors changes the gait.
    fb = task.simulate(genomes, keys, FeedbackSine(sine, np.full((3, J, 14), 0.3)))
    assert not np.array_equal(fb[0].root_pos, rollout[0].root_pos)


def test_same_fitness_with_one_or_two_workers_and_any_thread_count():
    task = task_for("physics.seconds=0.5", "physics.threads=1")
    genomes = task.space.sample(np.random.default_rng(5), 6)
    keys = eval_keys(7, 2, 6)
    one = task.evaluate(genomes, keys)
    two_threads = task_for("physics.seconds=0.5", "physics.threads=2").evaluate(genomes, keys)
    pool = ProcessPool(task, 2)
    try:
        two_workers = pool.evaluate(genomes, keys)
    finally:
        pool.close()
    assert one.fitness.tolist() == two_threads.fitness.tolist() == two_workers.fitness.tolist()
    assert one.info == two_workers.info
    assert len(set(one.fitness.tolist())) > 1  # the individuals do differ


# ------------------------------------------------------------------------------ CLI
def test_acceptance_run_replay_and_export(run_cli, tmp_path):
    gl.require()  # the run's champion.png and the replay need headless GL
    out = tmp_path / "q"
    r = run_cli("run", "quadruped-sine-ga", "--seed", "2", "--set", "ga.population=6",
                "--set", "ga.generations=2", "--set", "physics.seconds=1.5", "--out", str(out),
                "--quiet")
    assert r.returncode == 0, r.stderr
    best = json.loads((out / "best.json").read_text())
    assert best["fitness"] > 0 and best["info"]["distance"] > 0
    assert isinstance(best["info"]["labels"], list)
    assert set(best["info"]["labels"]) <= set(LABELS)
    assert (out / "champion.png").stat().st_size > 0
    videos = list(out.glob("champion.mp4")) + list(out.glob("champion.gif"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
    # The video was drawn from replay.npz: the champion's link poses, plan and terrain.
    saved = Replay.load(out / "replay.npz")
    assert saved.plan == BodyPlan.from_json((out / "robot.json").read_text())
    assert saved.frames == 45 and saved.track_body == "torso"

    video = tmp_path / "q2.mp4"
    r = run_cli("replay", str(out), "--video", str(video), "--seconds", "1", "--width", "96",
                "--height", "64")
    assert r.returncode == 0, r.stderr
    assert len(iio.imread(video, index=None, plugin="FFMPEG")) == 30

    xml = tmp_path / "q.xml"
    r = run_cli("export-model", str(out), "--format", "mjcf", "--out", str(xml))
    assert r.returncode == 0, r.stderr
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.nu == J and model.key("settled") is not None

    r = run_cli("export-model", str(tmp_path / "nothing"))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0


def test_throughput_benchmark_quick_json():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sim_throughput.py"),
                           "--quick", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for key in ("raw_steps_per_s", "open_loop_ratio", "closed_loop_ratio"):
        assert doc[key] > 0
    assert doc["open_loop_ratio"] == pytest.approx(
        doc["open_loop_steps_per_s"] / doc["raw_steps_per_s"], rel=0.01)


def test_per_individual_layouts_evaluate_the_same_alone_or_in_a_batch():
    task = task_for("terrain.kind='room'", "terrain.layout='individual'", "physics.seconds=0.5",
                    "physics.settle=0.2", "fitness.heading_deg=0")
    genomes = task.space.sample(np.random.default_rng(8), 4)
    keys = eval_keys(3, 1, 4)
    batch = task.evaluate(genomes, keys)
    alone = [task.evaluate(genomes[i : i + 1], keys[i : i + 1]).info[0] for i in range(4)]
    assert batch.info == alone
    assert len({task.terrain(k) for k in keys}) == 4  # four different rooms


BAD_SETTINGS = [
    ("physics.timestep=0", "physics.timestep"),
    ("physics.timestep=0.003", "physics.control_hz"),  # 20 ms is not whole 3 ms steps
    ("physics.seconds=-1", "physics.seconds"),
    ("physics.integrator='rk5'", "physics.integrator"),
    ("physics.threads=-1", "physics.threads"),
    ("physics.gravity=0", "physics.gravity"),  # not a setting
    ("robot.kp=0", "robot.kp"),
    ("robot.knee_lower_deg=90", "robot.knee_lower_deg"),
    ("robot.foot_friction_lateral=-1", "robot.foot_friction_lateral"),
    ("terrain.box_size=[0.5, 0.1]", "terrain.box_size"),
    ("terrain.layout='sometimes'", "terrain.layout"),
    ("terrain.free_radius=0.1", "terrain.free_radius"),  # boxes could overlap the robot
    ("terrain.free_radius=3", "terrain.free_radius"),  # no room left for boxes
    ("terrain.stairs_start=0.1", "terrain.stairs_start"),  # the robot inside the first step
    ("terrain.corridor_width=0.21", "terrain.corridor_width"),  # wider than the corridor
    ("fitness.measure='style'", "fitness.measure"),
    ("controller.min_hz=3", "controller.min_hz"),
]


@pytest.mark.parametrize("setting, key", BAD_SETTINGS, ids=[s for s, _ in BAD_SETTINGS])
def test_bad_physics_settings_are_one_line_errors_naming_the_key(setting, key):
    kind = {"free_radius": "room", "stairs": "stairs", "corridor": "corridor"}
    sets = [setting] + [f"terrain.kind='{k}'" for w, k in kind.items() if w in setting]
    with pytest.raises(UserError) as err:
        cfg, _ = build_config("quadruped-sine", sets)
        build_environment(cfg)
    message = str(err.value)
    assert "\n" not in message and key in message, message


def test_bad_settings_exit_2_with_one_line_from_the_cli(run_cli, tmp_path):
    for setting, words in (("terrain.kind='lava'", "terrain.kind"),
                           ("terrain.stairs_start=0.1", "terrain.stairs_start")):
        r = run_cli("run", "quadruped-sine-stairs", "--set", setting, "--out", str(tmp_path / "x"))
        assert r.returncode == 2, (setting, r.stderr)
        err = r.stderr.strip()
        assert err.count("\n") == 0 and words in err and "Traceback" not in err
