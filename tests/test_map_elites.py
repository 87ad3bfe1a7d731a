"""MAP-Elites and CMA-ME (pyribs behind our optimizer contract): they spread over the
behaviour space far beyond random search, keep every elite's genome exactly as it was
evaluated, take no cell for what measured nothing, and resume bit-identically from data."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.algorithms.map_elites import CMAME, CMAMESettings, MapElites, MapElitesSettings
from evobots.genomes import IntSpace, RealSpace
from evobots.registry import OPTIMIZERS
from evobots.runs.statedata import decode, encode

GENES = 12
#: Two measures: the mean of each half of the genes. Random genomes crowd the centre (the
#: mean of six uniform genes has a standard deviation of 0.12); a map must reach the edges.
SPACE = ([("a",), ("b",)], np.array([[0.0, 1.0], [0.0, 1.0]]))


def halves(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fitness (near 0.5 in every gene is best) and the two half means, of genes in [0, 1]."""
    fitness = -np.sum((x - 0.5) ** 2, axis=1)
    h = x.shape[1] // 2
    return fitness, np.column_stack([x[:, :h].mean(axis=1), x[:, h:].mean(axis=1)])


def make(kind: str = "map-elites", seed: int = 0, space=None, **kw):
    space = space or RealSpace.box(0.0, 1.0, GENES)
    names = ["a", "b"]
    cls, settings = ((MapElites, MapElitesSettings) if kind == "map-elites"
                     else (CMAME, CMAMESettings))
    base = {"population": 40, "generations": 25, "cells": 100, "cvt_samples": 5000}
    return cls(space, settings(**{**base, **kw}), np.random.default_rng(seed),
               measure_space=(names, SPACE[1]))


def run(opt, f=halves, log: list | None = None, steps: int | None = None):
    n = 0
    while not opt.done and (steps is None or n < steps):
        asked = opt.ask()
        if log is not None:
            log.append(asked.copy())
        fitness, measures = f(np.asarray(asked, dtype=np.float64))
        opt.tell(fitness, measures)
        n += 1
    return opt


def random_coverage(seed: int, evaluations: int) -> float:
    """The coverage random genomes reach with as many evaluations, in the same archive."""
    opt = make(seed=seed)
    opt.ask()  # builds the archive
    x = np.random.default_rng(seed).random((evaluations, GENES))
    fitness, measures = halves(x)
    opt.archive.add(solution=x, objective=fitness, measures=measures,
                    origin_generation=np.zeros(len(x), dtype=np.int64),
                    origin_index=np.arange(len(x)), labels=np.zeros(len(x), dtype=np.int64))
    return float(opt.archive.stats.coverage)


def test_both_are_registered_in_one_line_each():
    assert OPTIMIZERS.get("map-elites") is MapElites
    assert OPTIMIZERS.get("cma-me") is CMAME


@pytest.mark.parametrize("kind, kw", [("map-elites", {"emitter": "gaussian", "sigma": 0.1}),
                                      ("map-elites", {"emitter": "iso-line", "sigma": 0.02}),
                                      ("cma-me", {"sigma": 0.2})])
def test_a_map_covers_far_more_than_random_search_at_the_same_budget(kind, kw):
    mapped, rand = [], []
    for seed in range(3):
        opt = run(make(kind, seed, generations=100, **kw))
        mapped.append(opt.metrics()["coverage"])
        rand.append(random_coverage(seed, opt.evaluations))
        assert opt.metrics()["archive_size"] == round(opt.metrics()["coverage"] * 100)
    assert min(mapped) > max(rand) + 0.1, (mapped, rand)


def test_every_elite_is_the_genome_evaluated_where_it_says():
    log: list[np.ndarray] = []
    opt = run(make(emitter="iso-line"), log=log)
    elites = opt.elites()
    assert np.all(np.diff(elites["fitness"]) <= 0)  # best first
    for g, i, genome, fit in zip(elites["generation"], elites["index"], elites["genome"],
                                 elites["fitness"], strict=True):
        assert np.array_equal(log[g][i], genome)
        assert halves(genome[None])[0][0] == fit
    assert elites["fitness"][0] == opt.best_fitness
    assert all((log_g >= 0).all() and (log_g <= 1).all() for log_g in log)


def test_the_variation_emitter_maps_any_genome():
    space = IntSpace.uniform(10, GENES)

    def ints(x):
        return halves(x / 9.0)

    opt = run(make(space=space), f=ints)
    assert opt.kind == "variation"
    asked = opt.ask()
    assert asked.dtype == space.dtype and asked.min() >= 0 and asked.max() <= 9
    assert opt.metrics()["coverage"] > 0.3


def test_what_measured_nothing_takes_no_cell_and_the_search_goes_on():
    def broken(x):
        fitness, measures = halves(x)
        fitness[::3] = np.nan
        measures[1::3, 0] = np.inf
        return fitness, measures

    for kind in ("map-elites", "cma-me"):
        opt = run(make(kind, generations=10), f=broken)
        elites = opt.elites()
        assert np.isfinite(elites["fitness"]).all() and np.isfinite(elites["measures"]).all()
        assert not np.isin(elites["index"] % 3, [0, 1]).any()
        assert opt.metrics()["archive_size"] > 10


@pytest.mark.parametrize("kind, kw", [("map-elites", {"emitter": "gaussian"}),
                                      ("map-elites", {"emitter": "iso-line"}),
                                      ("map-elites", {"archive": "grid", "grid": [8, 8]}),
                                      ("cma-me", {})])
def test_resuming_from_data_mid_ask_is_bit_identical(kind, kw):
    ref_log: list[np.ndarray] = []
    ref = run(make(kind, 3, generations=12, **kw), log=ref_log)
    first = make(kind, 3, generations=12, **kw)
    log: list[np.ndarray] = []
    run(first, log=log, steps=5)
    first.ask()  # pending: the checkpoint holds the ask too
    state = decode(encode(first.state()))
    again = make(kind, 3, generations=12, **kw)
    again.load_state(state)
    run(again, log=log)
    assert len(log) == len(ref_log)
    assert all(np.array_equal(a, b) for a, b in zip(log, ref_log, strict=True))
    for key, value in ref.archive_data().items():
        assert np.array_equal(again.archive_data()[key], value), key


def test_a_checkpoint_of_another_ribs_version_is_refused_in_words():
    opt = run(make(generations=2))
    state = opt.state()
    state["qd_state"]["ribs"] = "0.0.1"
    with pytest.raises(ValueError, match="ribs 0.0.1"):
        make().load_state(state)


def test_a_zero_d_array_comes_back_zero_d():
    back = decode(encode({"x": np.asarray(1.5), "y": np.asarray(3, dtype=np.int32)}))
    assert back["x"].shape == () and back["y"].dtype == np.int32
