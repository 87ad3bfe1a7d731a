"""The thesis's own CGP (seed 002): its integer constant (4.2.1), its second wave node with
the first's settings (4.6.1), outputs scaled onto [-1, 1] (3.3.1), the joint-angle inputs
of 4.9 (3.1.2, 3.1.3), and the thesis-* sweeps as its tables have them (4.1.1, Table 4.1,
Table 4.9)."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess

import numpy as np
import pytest

from evobots.config import build_config
from evobots.controllers.base import ControllerIO
from evobots.controllers.cgp import CGPEncoding, CGPSettings, Graphs
from evobots.controllers.cgp_functions import CONST_INTEGERS, FUNCTIONS, wave
from evobots.errors import UserError
from evobots.report.cgp_export import to_c, to_python
from evobots.runs.sweep import load_sweep, sweep_names

from .conftest import make_task

IO = ControllerIO(tuple(f"s{i}" for i in range(3)), ("o0", "o1", "o2"), 0.02)


def _encoding(functions, sensors=True, **kw) -> CGPEncoding:
    """A 1 x 3 graph reading IO's three inputs (or, without sensors, eight inputs of 0.5)."""
    return CGPEncoding(CGPSettings(functions=functions, rows=1, columns=3, sensors=sensors,
                                   **kw), IO)


def _node(enc: CGPEncoding, name: str, params=(0, 0), sources=(0, 0)) -> list[int]:
    f = [fun.name for fun in enc.table].index(name)
    return [f, *sources, *params]


def test_the_integer_constant_gives_every_integer_of_its_range_and_only_those():
    p = np.linspace(0.0, 1.0, 256)[:, None].repeat(2, axis=1)
    got = FUNCTIONS["const-int"].fn(np.zeros(256), np.zeros(256), p, np.zeros(256))
    lo, hi = CONST_INTEGERS
    assert set(got.tolist()) == set(map(float, range(lo, hi + 1)))
    counts = np.unique(got, return_counts=True)[1]
    assert counts.max() - counts.min() <= 1  # each integer about equally likely
    # The old constant is unchanged: a float in [-1, 1].
    old = FUNCTIONS["const"].fn(np.zeros(256), np.zeros(256), p, np.zeros(256))
    assert old.min() == -1.0 and old.max() == 1.0 and len(np.unique(old)) == 256


def test_the_second_wave_takes_the_first_waves_attack_and_decay():
    enc = _encoding(["basic", "two-sine-shared"])
    t = np.linspace(0.0, 6.0, 301)
    x = np.full((1, len(t), 3), 0.5)
    # Node 0 a wave (attack 30, decay 200 of 255), node 1 the second wave with genes of its
    # own, node 2 a later wave with other settings; the outputs read nodes 1, 0 and 2.
    genome = np.array([*_node(enc, "wave", (30, 200)), *_node(enc, "wave2-shared", (250, 5)),
                       *_node(enc, "wave", (100, 160)), 3 + 1, 3 + 0, 3 + 2])[None]
    out = Graphs(enc.space, enc.table, genome).run(x, t)[0]
    attack, decay = (0.1 + 2.4 * v / 255 for v in (30, 200))
    np.testing.assert_allclose(out[:, 1], wave(t, attack, decay), atol=1e-12)
    np.testing.assert_allclose(out[:, 0], wave(t + 0.5 * (attack + decay), attack, decay),
                               atol=1e-12)
    assert np.abs(out[:, 0] - out[:, 2]).max() > 0.1  # not node 2's settings
    # The step kernel (a closed-loop controller's) computes the same.
    ctrl = enc.controller(genome)
    step = np.array([ctrl(float(v), np.full((1, 3), 0.5))[0] for v in t])
    np.testing.assert_allclose(step, np.clip(out, -1, 1), atol=1e-12)
    # Only node 2's wave active: the second wave follows it.
    later = genome.copy()
    later[0, -3:] = [3 + 1, 3 + 2, 3 + 2]
    got = Graphs(enc.space, enc.table, later).run(x, t)[0]
    a3, d3 = (0.1 + 2.4 * v / 255 for v in (100, 160))
    np.testing.assert_allclose(got[:, 0], wave(t + 0.5 * (a3 + d3), a3, d3), atol=1e-12)
    # Without an active wave it keeps its own, as the old wave2 always does.
    alone = genome.copy()
    alone[0, -3:] = 3 + 1
    own = Graphs(enc.space, enc.table, alone).run(x, t)[0, :, 0]
    a2, d2 = (0.1 + 2.4 * v / 255 for v in (250, 5))
    np.testing.assert_allclose(own, wave(t + 0.5 * (a2 + d2), a2, d2), atol=1e-12)
    old = _encoding(["basic", "two-sine"])
    g_old = np.array([*_node(old, "wave", (30, 200)), *_node(old, "wave2", (250, 5)),
                      *_node(old, "wave", (100, 160)), 3 + 1, 3 + 0, 3 + 2])[None]
    o = Graphs(old.space, old.table, g_old).run(x, t)[0, :, 0]
    np.testing.assert_allclose(o, own, atol=1e-12)
    # best.json shows the parameters the node really uses.
    nodes = enc.decode(genome[0])["nodes"]
    assert nodes["n1"]["params"] == nodes["n0"]["params"] != nodes["n2"]["params"]


def test_outputs_are_clipped_by_default_and_scaled_by_tanh_when_asked():
    t = np.linspace(0.0, 3.0, 151)
    x = np.full((1, len(t), 8), 0.5)
    for enc, scale in ((_encoding("basic", sensors=False), lambda v: np.clip(v, -1, 1)),
                       (_encoding("basic", sensors=False, output_scaling="tanh"), np.tanh)):
        # Outputs: wave + wave (reaching +-2), the wave itself, the wave's min with itself
        # (eight inputs, so node k is source 8 + k).
        genome = np.array([*_node(enc, "wave", (50, 50)), *_node(enc, "add", sources=(8, 8)),
                           *_node(enc, "min", sources=(8, 8)), 8 + 1, 8 + 0, 8 + 2])[None]
        raw = Graphs(enc.space, enc.table, genome).run(x, t)[0]
        assert np.abs(raw[:, 0]).max() > 1.9
        ctrl = enc.controller(genome)
        np.testing.assert_allclose(ctrl.open_loop(t)[0], scale(raw), atol=1e-12)
        step = np.array([ctrl(float(v), np.empty((1, 0)))[0] for v in t])
        np.testing.assert_allclose(step, scale(raw), atol=1e-12)
    # Not the same map: a bare wave reaches +-1 clipped, +-0.76 scaled.
    tanh = ctrl.open_loop(t)[0]
    assert 0.75 < np.abs(tanh[:, 1]).max() < 0.77


def test_sensor_groups_feed_the_graph_only_the_named_sensors():
    env = make_task("quadruped-cgp", "controller.sensors=['joints']", "physics.seconds=0.3")
    io = env.controller_io()
    assert len(io.inputs) == 8 and all(n.endswith("_angle") for n in io.inputs)
    assert env.encoding.space.n_inputs == 8 and env.encoding.input_names() == io.inputs
    full = make_task("quadruped-cgp", "controller.sensors=true", "physics.seconds=0.3")
    assert len(full.controller_io().inputs) == 14
    genome = env.space.sample(np.random.default_rng(3), 1)
    traj = env.simulate(genome, np.zeros((1, 3), dtype=np.int64))[0]
    cols = env.sensor_columns()
    assert cols is not None
    assert [full.controller_io().inputs[i] for i in cols] == list(io.inputs)
    # The graph saw exactly those columns at every step: replaying them gives the targets.
    ctrl = env.encoding.controller(genome)
    steps = len(traj.targets)
    times = np.arange(steps) * env.physics.control_dt
    again = np.array([ctrl(float(t), traj.sensors[k:k + 1, cols])[0]
                      for k, t in enumerate(times)])
    assert traj.sensors.shape[1] == 14
    assert np.abs(traj.targets).max() > 0
    np.testing.assert_allclose(again, traj.targets, atol=1e-12)
    rays = make_task("quadruped-cgp", "controller.sensors=['rays', 'joints']")
    assert rays.controller_io().inputs[:2] == ("ray_left", "ray_right")


def test_an_unknown_sensor_group_is_one_line_naming_the_key():
    with pytest.raises(UserError) as e:
        _ = make_task("quadruped-cgp", "controller.sensors=['joints', 'sonar']").encoding
    msg = str(e.value)
    assert "controller.sensors" in msg and "'sonar'" in msg and "\n" not in msg
    with pytest.raises(UserError, match=r"controller.sensors = \['joints'\]: this environment"):
        CGPEncoding(CGPSettings(sensors=["joints"]), IO)
    with pytest.raises(UserError, match="controller.sensors: name each sensor group once"):
        build_config("quadruped-cgp", ["controller.sensors=['joints', 'joints']"])


def _recorded_thesis(seed: int):
    env = make_task("quadruped-cgp", "controller.sensors=['joints']",
                    "controller.output_scaling='tanh'", "physics.seconds=1.0",
                    "controller.functions=['const-integer', 'two-sine-shared', 'sincos']")
    rng = np.random.default_rng(seed)
    for _ in range(50):  # a graph that uses the shared wave and the integer constant
        genome = env.space.sample(rng, 1)
        names = {n["function"] for n in env.encoding.decode(genome[0])["nodes"].values()}
        if {"wave", "wave2-shared", "const-int"} <= names:
            break
    traj = env.simulate(genome, np.zeros((1, 3), dtype=np.int64))[0]
    steps = len(traj.targets)
    cols = env.sensor_columns()
    return env, genome[0], np.arange(steps) * env.physics.control_dt, \
        traj.sensors[:steps, cols], traj.targets


def test_python_and_c_exports_repeat_the_thesis_controller(tmp_path):
    env, genome, times, inputs, targets = _recorded_thesis(5)
    assert {"wave", "wave2-shared", "const-int"} <= {
        n["function"] for n in env.encoding.decode(genome)["nodes"].values()}
    path = tmp_path / "controller.py"
    path.write_text(to_python(env.encoding, genome, "test"))
    spec = importlib.util.spec_from_file_location("exported_thesis", path)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    got = np.array([module.controller(t, list(x)) for t, x in zip(times, inputs, strict=True)])
    np.testing.assert_allclose(got, targets, rtol=0, atol=1e-9)
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc)")
    (tmp_path / "controller.c").write_text(to_c(env.encoding, genome, "test"))
    (tmp_path / "main.c").write_text(HARNESS)
    subprocess.run([cc, "-Wall", "-Werror", "-O1", "-o", str(tmp_path / "ctl"),
                    str(tmp_path / "main.c"), "-lm"], check=True, cwd=tmp_path)
    feed = "\n".join(" ".join(repr(float(v)) for v in [t, *x])
                     for t, x in zip(times, inputs, strict=True))
    out = subprocess.run([str(tmp_path / "ctl")], input=feed, capture_output=True, text=True,
                         check=True).stdout
    got_c = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    np.testing.assert_allclose(got_c, targets, rtol=0, atol=1e-9)


HARNESS = r"""
#include <stdio.h>
#include "controller.c"
int main(void) {
    double t, in[EVOBOTS_INPUTS], out[EVOBOTS_OUTPUTS];
    while (scanf("%lf", &t) == 1) {
        for (int i = 0; i < EVOBOTS_INPUTS; i++) if (scanf("%lf", &in[i]) != 1) return 1;
        evobots_controller(t, in, out);
        for (int i = 0; i < EVOBOTS_OUTPUTS; i++) printf("%.17g ", out[i]);
        printf("\n");
    }
    return 0;
}
"""

# Table 4.1 (seed 002, 4.1.1), read with X in the first four columns of the Const and
# Logarithm rows and dashes in the last three (see docs/thesis.md).
ALL5 = {"basic", "const-integer", "compare", "sincos", "log"}
TABLE_4_1 = {"thesis-node-functions": ALL5, "thesis-new-physics": ALL5,
             "thesis-anti-cheat": ALL5, "thesis-small-cgp": ALL5, "thesis-low-mutation": ALL5,
             "thesis-small-low-mutation": ALL5, "thesis-two-sine": ALL5,
             "thesis-stairs": {"basic", "compare", "sincos"},
             "thesis-random-boxes": {"basic", "compare", "sincos"},
             "thesis-joint-sensors": {"basic", "compare", "sincos"}}


def _sets(functions) -> str:
    names = [functions] if isinstance(functions, str) else list(functions)
    return next(n for n in names if n != "two-sine-shared")


def test_every_thesis_sweep_has_its_stairs_rows_under_its_own_physics():
    # Chapter 4's sweeps (thesis-symmetry and thesis-sensor-morphology are chapter 5's
    # future work: tests/test_symmetry.py, tests/test_sensor_morphology.py).
    future = {"thesis-symmetry", "thesis-sensor-morphology"}
    thesis = [n for n in sweep_names() if n.startswith("thesis-") and n not in future]
    assert set(thesis) == set(TABLE_4_1)
    for name in thesis:
        cells = load_sweep(name).cells()
        stairs = [c for c in cells if c.overrides.get("terrain.kind") == "stairs"]
        flat = [c for c in cells if c.overrides.get("terrain.kind") is None]
        expect = ["Stairs01", "Stairs02", "Stairs03"] if name == "thesis-node-functions" \
            else ["BasicFuncStairs01", "BasicFuncStairs02", "BasicFuncStairs03"]
        assert [c.name for c in stairs][:3] == expect, name
        ref = flat[0] if flat else cells[0]
        for c in stairs:
            # Everything but the terrain and the function set is the set's own.
            other = {k: v for k, v in c.overrides.items()
                     if not k.startswith("terrain.") and k != "controller.functions"}
            same = {k: v for k, v in ref.overrides.items()
                    if not k.startswith("terrain.") and k != "controller.functions"}
            assert other == same, (name, c.name)
            assert c.overrides["terrain.rise"] == 0.025 and c.overrides["terrain.steps"] == 5
        assert {_sets(c.overrides["controller.functions"]) for c in cells} == TABLE_4_1[name]
        for c in cells:
            assert c.overrides["controller.output_scaling"] == "tanh", (name, c.name)
    nf = load_sweep("thesis-node-functions").cells()
    assert nf[0].overrides["fitness.measure"] == "distance"
    assert nf[-1].overrides["physics.seconds"] == 5.0  # the stairs rows too
    ac = {c.name: c for c in load_sweep("thesis-anti-cheat").cells()}
    assert "back-contact" in ac["BasicFuncStairs02"].overrides["fitness.zero_on"]
    assert "back-contact" not in load_sweep("thesis-new-physics").cells()[-1].overrides[
        "fitness.zero_on"]
    two = load_sweep("thesis-two-sine").cells()
    assert all("two-sine-shared" in c.overrides["controller.functions"] for c in two)


def test_the_joint_sensor_sweep_reads_the_eight_joint_angles():
    sweep = load_sweep("thesis-joint-sensors")
    for c in sweep.cells():
        assert c.overrides["controller.sensors"] == ["joints"]
    c = sweep.cells()[0]
    config, _ = build_config(sweep.spec.base, seed=c.seed, overrides=c.overrides)
    from evobots.runs.experiment import build_environment

    env = build_environment(config)
    assert env.encoding.space.n_inputs == 8
    assert all(n.endswith("_angle") for n in env.controller_io().inputs)
