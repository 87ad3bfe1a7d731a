"""Symmetric gaits (seed 002, 5.1.1 and 5.2.1): coupled legs, the symmetry score and the
lame label, the symmetry reward, and the thesis-symmetry sweep's table."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.config import build_config
from evobots.errors import UserError
from evobots.problem import environment_for
from evobots.sim.measures import gait_symmetry


def _quadruped(*sets: str):
    return environment_for(build_config("quadruped-sine", list(sets))[0])


@pytest.mark.parametrize(("symmetry", "genes", "pairs"), [
    ("trot", 1 + 3 * 3, {"RR": ("FL", 0.0), "FR": ("FL", 0.5), "RL": ("FL", 0.5)}),
    ("pace", 1 + 3 * 3, {"RL": ("FL", 0.0), "FR": ("FL", 0.5), "RR": ("FL", 0.5)}),
    ("bound", 1 + 3 * 3, {"FR": ("FL", 0.0), "RL": ("FL", 0.5), "RR": ("FL", 0.5)}),
    ("mirror", 1 + 3 * 5, {"FR": ("FL", 0.5), "RR": ("RL", 0.5)}),
])
def test_coupled_legs_follow_their_leader_and_have_no_genes(symmetry, genes, pairs):
    env = _quadruped(f"controller.symmetry={symmetry}")
    assert env.space.width == genes  # free: 1 + 3 x 9 = 28
    genome = env.space.sample(np.random.default_rng(0), 3)
    gait = env.encoding.controller(genome)
    t = np.linspace(0, 3, 151)
    out = gait.open_loop(t)
    names = env.controller_io().outputs
    hz = gait.frequency[:, 0]
    for follower, (leader, phase) in pairs.items():
        for part in ("hip", "knee"):
            f, lead = names.index(f"{follower}_{part}"), names.index(f"{leader}_{part}")
            # A follower phase-shifted by s cycles is its leader s / f seconds later.
            later = gait.targets(t + phase / hz[0])
            assert np.allclose(out[0, :, f], later[0, :, lead])
    free = _quadruped().encoding.controller(np.zeros((1, 28)) + 0.5)
    assert free.n_outputs == gait.n_outputs == 9


@pytest.mark.parametrize("symmetry", ["trot", "mirror"])
def test_a_coupled_cgp_graph_computes_the_leaders_and_the_followers_take_theirs(symmetry):
    """Seed 002, 5.2.1 for CGP: fewer outputs to evolve; a follower in phase takes its
    leader's target, one half a cycle apart its reflection about mid-range."""
    from evobots.robots.quadruped import LEG_COUPLINGS

    sets = ["controller.kind=cgp", "physics.seconds=1.0"]
    free = environment_for(build_config("quadruped-cgp", sets)[0])
    env = environment_for(build_config("quadruped-cgp", [*sets,
                                                         f"controller.symmetry={symmetry}"])[0])
    legs = LEG_COUPLINGS[symmetry]
    assert env.space.n_outputs == 9 - 2 * len(legs) and env.space.width < free.space.width
    genome = env.space.sample(np.random.default_rng(1), 4)
    ctrl = env.encoding.controller(genome)
    out = ctrl.open_loop(np.linspace(0, 2, 101))
    names = env.controller_io().outputs
    assert out.shape[2] == 9
    for follower, leader, phase in legs:
        for part in ("hip", "knee"):
            f, lead = names.index(f"{follower}_{part}"), names.index(f"{leader}_{part}")
            assert np.array_equal(out[..., f], out[..., lead] * (-1.0 if phase else 1.0))
    # Closed loop the same rule holds, step by step.
    sensed = environment_for(build_config("quadruped-cgp-sensors", [
        "physics.seconds=1.0", f"controller.symmetry={symmetry}"])[0])
    g = sensed.space.sample(np.random.default_rng(2), 3)
    step = sensed.controller(g)(0.1, np.random.default_rng(3).random((3, 14)))
    follower, leader, phase = legs[-1]
    assert np.array_equal(step[:, names.index(f"{follower}_hip")],
                          step[:, names.index(f"{leader}_hip")] * (-1.0 if phase else 1.0))
    d = env.decode(genome[0])
    assert d["symmetry"] == symmetry and set(d["outputs"]) <= {f"{lg}_{p}" for lg, _, _ in
                                                              [("FL", 0, 0), ("RL", 0, 0)]
                                                              for p in ("hip", "knee")} | {
        "spine"}
    program = env.encoding.program(genome[0])
    assert f"{symmetry}: the other joints follow:" in program.note


def test_a_coupling_the_outputs_do_not_offer_is_one_line():
    from evobots.controllers.base import ControllerIO
    from evobots.controllers.sine import SineEncoding, SineSettings

    with pytest.raises(UserError, match=r"controller.symmetry = 'trot': this environment's "
                                        r"outputs couple as free$"):
        SineEncoding(SineSettings(symmetry="trot"), ControllerIO(("a",), ("x", "y"), 0.02))


def test_the_symmetry_score_names_the_gait_and_the_lame_leg():
    t = np.linspace(0, 4, 200)

    def leg(phase, size=1.0):
        return size * np.stack([np.sin(2 * np.pi * (t + phase)),
                                np.cos(2 * np.pi * (t + phase))], axis=1)

    trot = gait_symmetry({"FL": leg(0), "RR": leg(0), "FR": leg(0.5), "RL": leg(0.5)})
    assert trot["gait"] == "trot" and trot["score"] == 1.0 and trot["pace_score"] == 0.0
    bound = gait_symmetry({"FL": leg(0), "FR": leg(0), "RL": leg(0.5), "RR": leg(0.5)})
    assert bound["gait"] == "bound" and bound["score"] == 1.0
    rng = np.random.default_rng(0)
    loose = gait_symmetry({k: rng.normal(size=(200, 2)) for k in ("FL", "FR", "RL", "RR")})
    assert loose["score"] < 0.1 and not loose["lame"]
    dragged = gait_symmetry({"FL": leg(0), "RR": leg(0), "FR": leg(0.5), "RL": leg(0.5, 0.01)})
    assert dragged["lame"] == ["RL"]


def test_a_walk_reports_its_symmetry_and_the_reward_scales_the_speed():
    keys = np.zeros((4, 3), dtype=np.int64)
    plain = _quadruped("physics.seconds=2.0", "controller.symmetry=trot")
    genomes = plain.space.sample(np.random.default_rng(2), 4)
    base = plain.evaluate(genomes, keys)
    scores = np.array([i["symmetry"]["score"] for i in base.info])
    assert (scores > 0.5).all()  # a coupled trot is a trot, whatever its genes
    rewarded = _quadruped("physics.seconds=2.0", "controller.symmetry=trot",
                          "fitness.symmetry_reward=0.5")
    got = rewarded.evaluate(genomes, keys)
    assert np.allclose(got.fitness, base.fitness * (0.5 + 0.5 * scores))
    assert [i["unrewarded"] for i in got.info] == [round(f, 6) for f in base.fitness]


def test_the_symmetry_sweep_answers_with_speed_symmetry_and_lame_champions(tmp_path):
    from evobots.cli import main

    out = tmp_path / "sym"
    assert main(["sweep", "thesis-symmetry", "--quick", "--seeds", "1", "--out", str(out)]) == 0
    lines = (out / "table.md").read_text().splitlines()
    assert "| Legs | Symmetry reward | Average Best Fitness | 95% CI | Unrewarded (mean) | " \
           "Symmetry (mean) | Lame champions | Seeds | Note |" in lines
    rows = {tuple(c.strip() for c in ln.split("|")[1:3]): ln.split("|") for ln in lines
            if ln.startswith("| ") and not ln.startswith("| Legs")}
    assert len(rows) == 10
    symmetry = {k: float(v[6]) for k, v in rows.items()}
    assert symmetry[("trot", "0")] > symmetry[("free", "0")] + 0.3
    assert all(v[7].strip().endswith("of 1") for v in rows.values())
    # Without a reward the fitness is the walk's; with it, the walk's is kept beside it.
    for (_legs, w), v in rows.items():
        best, plain = float(v[3]), float(v[5])
        assert best == plain if w == "0" else best <= plain + 1e-9
