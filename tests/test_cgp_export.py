"""Exported CGP controllers (C and Python) compute what the simulated controller did."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess

import numpy as np
import pytest

from evobots.controllers.cgp_graph import active_graph
from evobots.report.cgp_diagram import draw_graph, to_dot
from evobots.report.cgp_export import to_c, to_python

from .conftest import make_task

CC = shutil.which("cc")
FUNCTIONS = "['sincos', 'two-sine', 'log', 'compare', 'const']"

HARNESS = r"""
#include <stdio.h>
#include "controller.c"
int main(void) {
    double t, in[EVOBOTS_INPUTS > 0 ? EVOBOTS_INPUTS : 1], out[EVOBOTS_OUTPUTS];
%(state)s
    while (scanf("%%lf", &t) == 1) {
        for (int i = 0; i < EVOBOTS_INPUTS; i++) if (scanf("%%lf", &in[i]) != 1) return 1;
        evobots_controller(%(arg)st, in, out);
        for (int i = 0; i < EVOBOTS_OUTPUTS; i++) printf("%%.17g ", out[i]);
        printf("\n");
    }
    return 0;
}
"""


def _recorded(mode: str, sensors: bool, seed: int):
    """A random graph driving the quadruped for a second: its genome, the inputs it saw
    at each control step, their times and the targets it sent."""
    env = make_task("quadruped-cgp", f"controller.mode='{mode}'",
                    f"controller.sensors={str(sensors).lower()}",
                    f"controller.functions={FUNCTIONS}", "physics.seconds=1.0",
                    "controller.rows=3", "controller.columns=6")
    genome = env.space.sample(np.random.default_rng(seed), 1)
    traj = env.simulate(genome, np.zeros((1, 3), dtype=np.int64))[0]
    steps = len(traj.targets)
    times = np.arange(steps) * env.physics.control_dt
    inputs = traj.sensors[:steps] if sensors else np.full((steps, 8), 0.5)
    return env, genome[0], times, inputs, traj.targets


CASES = [("cyclic", True), ("recurrent", True), ("feed-forward", True), ("cyclic", False)]


@pytest.mark.parametrize("mode, sensors", CASES)
def test_python_export_repeats_the_simulated_controller(mode, sensors, tmp_path):
    env, genome, times, inputs, targets = _recorded(mode, sensors, seed=11)
    path = tmp_path / "controller.py"
    path.write_text(to_python(env.encoding, genome, "test"))
    spec = importlib.util.spec_from_file_location("exported", path)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert "evobots" not in path.read_text().split('"""', 2)[2]  # imports nothing of ours
    ctrl = module.Controller()
    got = np.array([ctrl(t, list(x)) for t, x in zip(times, inputs, strict=True)])
    assert np.abs(targets).max() > 0  # the graph does something
    np.testing.assert_allclose(got, targets, rtol=0, atol=1e-9)


@pytest.mark.skipif(CC is None, reason="no C compiler (cc)")
@pytest.mark.parametrize("mode, sensors", CASES)
def test_c_export_compiles_without_warnings_and_repeats_the_controller(mode, sensors,
                                                                       tmp_path):
    env, genome, times, inputs, targets = _recorded(mode, sensors, seed=12)
    (tmp_path / "controller.c").write_text(to_c(env.encoding, genome, "test"))
    recurrent = mode == "recurrent"
    (tmp_path / "main.c").write_text(HARNESS % {
        "state": "    struct evobots_state s; evobots_reset(&s);" if recurrent else "",
        "arg": "&s, " if recurrent else ""})
    assert CC is not None
    proc = subprocess.run([CC, "-Wall", "-Werror", "-c", "controller.c", "-o", "c.o"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    proc = subprocess.run([CC, "-Wall", "-Werror", "main.c", "-o", "main", "-lm"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    feed = "\n".join(" ".join(repr(float(v)) for v in [t, *x])
                     for t, x in zip(times, inputs, strict=True))
    run = subprocess.run([str(tmp_path / "main")], input=feed, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    got = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    np.testing.assert_allclose(got, targets, rtol=0, atol=1e-9)


def test_diagram_draws_every_active_node_and_marks_cycles(tmp_path):
    env, genome, *_ = _recorded("cyclic", True, seed=13)
    graph = active_graph(env.encoding, genome)
    dot = to_dot(graph)
    for node in graph.nodes:
        assert f"n{node.index} [label=" in dot
    kinds = {graph.edge_kind(s, n.index) for n in graph.nodes for s in n.sources}
    if "cycle" in kinds:
        assert "style=dashed" in dot
    paths = draw_graph(graph, tmp_path / "cgp.svg")
    assert [p.name for p in paths] == ["cgp.svg", "cgp.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert "<svg" in paths[0].read_text()[:500]
