"""CGP: genomes, the batch kernel against a plain interpreter, mutations, the (1+λ)-ES."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evobots.config import build_config, load_source, validate
from evobots.controllers.base import ControllerIO
from evobots.controllers.cgp import CGPEncoding, CGPSettings
from evobots.controllers.cgp_functions import FUNCTION_SETS, WAVE_SECONDS, function_table, wave
from evobots.genomes.cgp import FUNCTION, OUTPUT, PARAM, SOURCE, CGPSpace
from evobots.runs import Experiment

IO = ControllerIO(("a", "b", "c"), ("y", "z"), 0.02, fixed_inputs=True)


def encoding(**kw) -> CGPEncoding:
    return CGPEncoding(CGPSettings(**kw), IO)


# ---------------------------------------------------------------------------- reference
def interpret(enc: CGPEncoding, genome: np.ndarray, x: np.ndarray, times: np.ndarray
              ) -> np.ndarray:
    """One genome, one case at a time, every node in order: the textbook way."""
    sp, table = enc.space, enc.table
    fn, src, par, outs = sp.split(genome[None])
    ni, nn = sp.n_inputs, sp.n_nodes
    scale = sp.param_levels - 1
    memory = np.zeros(nn)
    result = []
    for case, t in zip(x, times, strict=True):
        vals = np.concatenate([case, memory if sp.mode == "recurrent" else np.zeros(nn)])
        for _ in range(2 if sp.mode == "cyclic" else 1):
            for k in range(nn):
                f = table[fn[0, k]]
                a = vals[src[0, k, 0]] if f.arity >= 1 else 0.0
                b = vals[src[0, k, 1]] if f.arity >= 2 else a
                p = (par[0, k] / scale)[None, None, :] if sp.n_params else np.zeros((1, 1, 0))
                with np.errstate(all="ignore"):
                    v = f.fn(np.array([[a]]), np.array([[b]]), p, np.array([[t]]))
                vals[ni + k] = float(np.clip(v, -1e12, 1e12).ravel()[0])
        memory = vals[ni:].copy()
        result.append(vals[outs[0]])
    return np.array(result)


@pytest.mark.parametrize("mode", ["feed-forward", "cyclic", "recurrent"])
@pytest.mark.parametrize("functions", ["basic", "const", "compare", "sincos", "log",
                                       "two-sine", "boolean-xor", "arithmetic"])
def test_batch_kernel_equals_a_plain_interpreter(mode, functions):
    enc = encoding(mode=mode, functions=functions, rows=3, columns=6, levels_back=2)
    rng = np.random.default_rng(hash((mode, functions)) % 2**32)
    pop = enc.space.sample(rng, 12)
    x = rng.uniform(-1.5, 1.5, (7, 3))
    times = np.arange(7) * 0.37
    graphs = enc.graphs(pop)
    if mode == "recurrent":  # one step at a time, the memory carried along
        memory = graphs.values(1)
        got = np.concatenate([graphs.run(np.broadcast_to(x[i], (12, 1, 3)), times[i], memory)
                              for i in range(7)], axis=1)
    else:
        got = graphs.run(x, times)
    for i in range(12):
        np.testing.assert_allclose(got[i], interpret(enc, pop[i], x, times), rtol=1e-12,
                                   atol=1e-12)


def test_sources_respect_each_connection_mode():
    rng = np.random.default_rng(1)
    for mode in ("feed-forward", "cyclic", "recurrent"):
        sp = CGPSpace(3, 2, 2, 8, (2, 1, 0), levels_back=2, mode=mode)
        pop = sp.sample(rng, 200)
        pop = sp.mutate_rate(rng, pop, 0.3)
        _, src, _, outs = sp.split(pop)
        node = np.arange(sp.n_nodes)[None, :, None]
        col = node // sp.rows
        s = src - sp.n_inputs
        assert (outs < sp.n_inputs + sp.n_nodes).all() and (outs >= 0).all()
        if mode == "feed-forward":  # inputs, or nodes 1..levels_back columns back
            ok = (s < 0) | ((s // sp.rows < col) & (s // sp.rows >= col - 2))
        elif mode == "recurrent":  # an earlier column, or a recurrent link (never an input)
            ok = (s < 0) | (s // sp.rows < col) | (s // sp.rows >= col)
            rec = s // sp.rows >= col
            assert rec.any() and (rec.mean() < 0.35)  # recurrent_probability 0.1 per gene
        else:
            ok = s < sp.n_nodes
        assert ok.all(), mode
        assert (src >= 0).all()


def test_active_nodes_follow_the_outputs_through_cycles():
    # 2 inputs, 4 nodes in one row; functions: 0 = add (2), 1 = abs (1)
    sp = CGPSpace(2, 1, 1, 4, (2, 1), mode="cyclic")
    # node0 = add(in0, n3); node1 = abs(n1) (unused); node2 = abs(in1, [n1 ignored]);
    # node3 = add(n0, n2); output = n3: n0 and n3 form a cycle, n2 feeds n3.
    g = np.array([0, 0, 5, 1, 3, 0, 1, 1, 3, 0, 2, 4, 5])
    assert sp.active(g[None])[0].tolist() == [True, False, True, True]
    expressed = sp.expressed(g[None])[0]
    assert expressed[7] and not expressed[8]  # abs reads one source: the second is junk
    assert not expressed[3:6].any()


def test_mutations_change_what_they_say():
    rng = np.random.default_rng(3)
    sp = encoding(functions="basic", rows=4, columns=10, mode="feed-forward").space
    pop = sp.sample(rng, 400)
    per_gene = sp.mutate_rate(rng, pop, 0.05)
    assert abs((per_gene != pop).mean() - 0.05) < 0.01  # a mutated gene always changes
    points = np.stack([sp.mutate_points(rng, pop[i : i + 1], 3)[0] for i in range(50)])
    assert ((points != pop[:50]).sum(axis=1) == 3).all()
    single = sp.mutate_active(rng, pop)
    changed = (sp.phenotype(single) != sp.phenotype(pop)).any(axis=1)
    assert changed.all()
    kinds = sp.gene_kinds()
    assert set(np.unique(kinds)) == {FUNCTION, SOURCE, PARAM, OUTPUT}
    fn = single[:, kinds == FUNCTION]
    assert fn.min() >= 0 and fn.max() < sp.n_functions


def test_wave_rises_in_attack_and_falls_in_decay():
    t = np.linspace(0, 3, 301)
    w = wave(t, np.float64(0.5), np.float64(1.0))
    assert w[0] == pytest.approx(-1) and w[50] == pytest.approx(1)  # top after 0.5 s
    assert w[150] == pytest.approx(-1) and np.abs(w).max() <= 1 + 1e-12  # period 1.5 s
    assert WAVE_SECONDS[0] > 0


def test_function_sets_are_the_thesis_sets():
    names = {k: [f.name for f in function_table(k)] for k in FUNCTION_SETS}
    basic = ["add", "sub", "mul", "div", "wave", "min", "max"]
    assert names["basic"] == basic
    assert names["const"] == [*basic, "const"]
    assert names["compare"] == [*basic, "abs", "compare"]
    assert names["sincos"] == [*basic, "sin", "cos"]
    assert names["log"] == [*basic, "exp", "ln", "log10"]
    assert [f.name for f in function_table(["sincos", "two-sine"])] == [
        *basic, "sin", "cos", "wave2"]
    div = function_table("arithmetic")[3].fn
    z = np.zeros(3)
    assert div(np.ones(3), z, z, z).tolist() == [0, 0, 0]
    ln = function_table("log")[8].fn
    assert np.isfinite(ln(np.array([0.0, -2.0]), z[:2], z, z)).all()


def test_recurrent_controllers_remember_and_reset_forgets():
    enc = CGPEncoding(CGPSettings(mode="recurrent", functions="basic", rows=2, columns=6),
                      ControllerIO(tuple("abcdefgh"), ("y",), 0.02))
    rng = np.random.default_rng(9)
    ctrl = enc.controller(enc.space.sample(rng, 30))
    first = ctrl.open_loop(np.arange(20) * 0.02)
    again = ctrl.open_loop(np.arange(20) * 0.02)
    np.testing.assert_array_equal(first, again)
    stepped = np.stack([ctrl(i * 0.02, np.empty((30, 0))) for i in range(20)], axis=1)
    np.testing.assert_array_equal(stepped, first)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl(0.0, np.empty((30, 0))), first[:, 0])


# ---------------------------------------------------------------------------- search
def _solve(preset: str, seed: int, *sets: str) -> tuple[float, int]:
    cfg, _ = build_config(preset, list(sets), seed)
    exp = Experiment.assemble(cfg)
    exp.evolve()
    return exp.optimizer.best_fitness, exp.optimizer.evaluations


def test_es_skips_neutral_children_and_counts_only_real_evaluations():
    cfg, _ = build_config("cgp-parity3", ["es.generations=300"], 2)
    exp = Experiment.assemble(cfg)
    rows = exp.evolve()
    evaluated = rows[-1]["evaluations"]
    assert evaluated < 5 + 4 * 299  # many children change only junk genes
    assert exp.optimizer.evaluations == evaluated
    # The parent never gets worse (elitist), and drifts on equal fitness.
    best = [r["best_ever"] for r in rows]
    assert best == sorted(best)


def test_even_3_parity_is_solved_by_most_seeds():
    results = [_solve("cgp-parity3", s, "es.generations=3000") for s in range(6)]
    solved = [e for f, e in results if f >= 1.0]
    assert len(solved) >= 5, results
    assert np.median(solved) < 8_000


def test_koza_1_is_solved_with_every_hit():
    results = [_solve("cgp-koza1", s, "es.generations=3000") for s in range(4)]
    assert sum(f >= 1.0 for f, _ in results) >= 3, results


def test_single_active_and_point_mutation_also_solve_parity():
    for kind in ("single-active", "point"):
        results = [_solve("cgp-parity3", s, f"es.mutation='{kind}'", "es.mutation_points=2",
                          "es.generations=3000") for s in range(3)]
        assert sum(f >= 1.0 for f, _ in results) >= 2, (kind, results)


def test_the_generational_ga_runs_cgp_too():
    """Miller and Harding's setup (seed 002, 2.3.1) on the GA: 40, tournament 5, elitism 5,
    no crossover, mutation on 5 % of the genes."""
    data, _ = load_source("cgp-parity3")
    data["optimizer"] = {"kind": "ga", "population": 40, "generations": 60,
                         "crossover_rate": 0.0, "mutation_rate": 0.05, "tournament_size": 5,
                         "elitism": 5, "target_fitness": 1.0}
    exp = Experiment.assemble(validate(data, "test"))
    rows = exp.evolve()
    assert rows[-1]["evaluations"] == 40 + 35 * (len(rows) - 1)
    assert exp.optimizer.best_fitness >= 0.875


def test_a_solved_run_records_its_evaluations_to_success(tmp_path):
    from evobots.runs import RunLoop

    cfg, name = build_config("cgp-parity3", [], 1)
    runner = RunLoop.create(cfg, tmp_path / "p3", preset=name)
    result = runner.run()
    best = json.loads((tmp_path / "p3" / "best.json").read_text())
    assert result.best_fitness == 1.0 and result.stop_reason == "target_fitness"
    assert best["evaluations_to_success"] == best["evaluations"] == result.evaluations
    assert best["phenotype"]["problem"] == "parity" and best["phenotype"]["active_nodes"] > 0
    assert (tmp_path / "p3" / "cgp.svg").exists() and (tmp_path / "p3" / "controller.c").exists()
