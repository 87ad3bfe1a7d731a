"""NaN and ±inf fitness: kept as measured, ranked (NaN worst, +inf best), said once a
generation in one line, and a run of nothing but NaN stops in one line.

Each row of the tables is a fitness pattern and what the run directory, the optimizer and
the messages must then say.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import evobots
from evobots.algorithms import GA, GASettings, rank_values, select
from evobots.algorithms.es import ES, ESSettings
from evobots.errors import UserError
from evobots.genomes import BitSpace, RealSpace
from evobots.runs.store import RunStore

NAN, INF = math.nan, math.inf


def first_rows_nan(x):
    """OneMax, but the first 3 rows of every batch measured nothing."""
    f = x.sum(axis=1).astype(np.float64)
    f[:3] = np.nan
    return f


def all_ones_infinite(x):
    """OneMax, where the all-ones genome is infinitely good."""
    f = x.sum(axis=1).astype(np.float64)
    f[x.all(axis=1)] = np.inf
    return f


def all_nan(x):
    return np.full(len(x), np.nan)


def nan_or_minus_inf(x):
    """Only -inf (a number: the worst) and NaN (no number)."""
    return np.where(x[:, 0] == 1, -np.inf, np.nan)


GENES = 6
POP = 10
GENS = 5

# name: (function, NaN values in every generation, a +inf measured, the champion's fitness)
RUNS = {
    "some NaN": (first_rows_nan, 3, False, None),
    "+inf is the best": (all_ones_infinite, 0, True, INF),
    "-inf beats NaN": (nan_or_minus_inf, None, False, -INF),
}


@pytest.mark.parametrize("name", RUNS)
def test_non_finite_fitness_is_kept_ranked_and_said(name, tmp_path, capsys):
    fn, nans, inf, champion = RUNS[name]
    run = evobots.evolve(fn, BitSpace(GENES), population=POP, generations=GENS, seed=3,
                         out=tmp_path / "r", mutation_rate=0.2)
    err = capsys.readouterr().err
    every = RunStore(tmp_path / "r").individuals()
    raw = np.concatenate(every)
    genomes_nan = [int(np.isnan(g).sum()) for g in every]
    # fitness.f64 keeps the values as measured: the NaNs where the function gave them.
    if nans is not None:
        assert all(n == nans for n in genomes_nan)
    assert np.isposinf(raw).any() == inf
    if champion is None:
        champion = float(np.nanmax(raw))
    assert float(np.nanmax(raw)) == champion  # the best measured, NaN left out
    # One line a generation for each generation with NaN, exactly the count fitness.f64 has.
    lines = [line for line in err.splitlines() if "were NaN" in line]
    expected = [f"evobots: warning: {n} of {len(g)} fitness values were NaN in generation "
                f"{i} (ranked worst)" for i, (n, g) in enumerate(zip(genomes_nan, every,
                                                                      strict=True)) if n]
    assert lines == expected and (nans == 0) == (not lines)
    # history.csv: the statistics of the numbers; best.json the champion's raw value.
    history = run.history
    assert history["best"].tolist() == [float(np.nanmax(g)) for g in every]
    assert history["best_ever"][-1] == champion
    best = json.loads((tmp_path / "r" / "best.json").read_text())
    assert best["fitness"] == (champion if math.isfinite(champion) else str(champion))
    assert run.best.fitness == champion
    if name == "-inf beats NaN":  # every genome scored -inf starts with 1
        assert run.best.genome[0] == 1 and not np.isnan(history["mean"]).any()
    assert "Warning" not in err


def test_a_run_of_nothing_but_nan_stops_in_one_line(tmp_path, run_cli):
    with pytest.raises(UserError) as e:
        evobots.evolve(all_nan, RealSpace.box(-1, 1, 3), population=8, generations=4,
                       out=tmp_path / "r")
    message = str(e.value)
    assert message == ("tests.test_nan_fitness:all_nan: every fitness value was NaN (8 of 8 "
                       "in generation 0); the run stops, as there is nothing to select on")
    assert not (tmp_path / "r" / "best.json").exists()
    r = run_cli("resume", str(tmp_path / "r"), "--quiet")
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [f"evobots: error: {message}"]


# ---------------------------------------------------------------- the rules, in the optimizers
F = np.array([NAN, -INF, 0.0, 1.0, INF, NAN])  # worst to best: NaN, -inf, 0, 1, inf


@pytest.mark.parametrize("kind,expect", [
    ("best", [4, 3, 2, 1]),               # in order, the NaNs last
    ("roulette", "only 4"),               # +inf takes every chance
    ("truncation", {2, 3, 4}),            # the top half
    ("tournament", "never a NaN over a number"),
    ("rank", "NaN least"),
])
def test_selection_ranks_nan_worst_and_inf_best(kind, expect):
    rng = np.random.default_rng(0)
    idx = select(rng, F, 4 if kind == "best" else 3000, kind, tournament_size=2)
    if kind == "best":
        assert idx.tolist() == expect
    elif kind == "roulette":
        assert set(idx.tolist()) == {4}
    elif kind == "truncation":
        assert set(idx.tolist()) == expect
    elif kind == "tournament":
        counts = np.bincount(idx, minlength=F.size)
        assert counts[4] > counts[3] > counts[2] > counts[1] > max(counts[0], counts[5])
    else:
        counts = np.bincount(idx, minlength=F.size)
        assert counts[4] > counts[3] > counts[2] > counts[1] > max(counts[0], counts[5])


def test_roulette_without_inf_gives_nan_and_minus_inf_no_chance():
    f = np.array([NAN, 1.0, 3.0, -INF])
    idx = select(np.random.default_rng(0), f, 4000, "roulette")
    counts = np.bincount(idx, minlength=4)
    assert counts[0] == counts[3] == 0 and 0.2 < counts[1] / counts[2] < 0.45


def test_rank_values_keep_the_order_and_leave_finite_fitness_alone():
    ranked = rank_values(F)
    assert np.isfinite(ranked).all()
    assert ranked[0] == ranked[5] < ranked[1] < ranked[2] < ranked[3] < ranked[4]
    finite = np.array([3.0, -1.0, 2.5])
    assert rank_values(finite) is finite


GA_TABLE = {
    # name: (generation 0's fitness, the best then, the elite's index)
    "NaN is no best": ([NAN, NAN, 2.0, NAN], 2.0, 2),
    "+inf is the best": ([1.0, INF, 5.0, NAN], INF, 1),
    "-inf over NaN": ([NAN, -INF, NAN, NAN], -INF, 1),
}


@pytest.mark.parametrize("name", GA_TABLE)
def test_the_ga_keeps_raw_fitness_and_ranks_it(name):
    first, best, elite = GA_TABLE[name]
    settings = GASettings(population=4, generations=5, elitism=1)
    ga = GA(BitSpace(8), settings, np.random.default_rng(1))
    pop = ga.ask().copy()
    ga.tell(np.array(first))
    assert np.array_equal(ga.fitness, first, equal_nan=True)  # as measured
    assert ga.best_fitness == best and np.array_equal(ga.best_genome, pop[elite])
    ga.ask()
    ga.tell(np.zeros(3))  # the elite survives in row 0, the children score 0
    assert np.array_equal(ga.population[0], pop[elite]) and ga.fitness[0] == best
    assert ga.best_fitness == max(best, 0.0)


ES_TABLE = {
    # name: (the parent's fitness, the children's, the parent's fitness after)
    "a NaN child never replaces a number": (1.0, [NAN, NAN], 1.0),
    "a number replaces a NaN parent": (NAN, [NAN, -5.0], -5.0),
    "+inf replaces anything": (7.0, [INF, 3.0], INF),
    "NaN children drift on a NaN parent": (NAN, [NAN, NAN], NAN),
}


@pytest.mark.parametrize("name", ES_TABLE)
def test_the_es_adopts_by_rank(name):
    parent, kids, after = ES_TABLE[name]
    es = ES(RealSpace.box(-1, 1, 4), ESSettings(population=2, generations=9,
                                                mutation_rate=1.0),
            np.random.default_rng(2))
    es.ask()
    es.tell(np.array([parent, parent - 10 if math.isfinite(parent) else NAN, NAN]))
    assert es.parent_fitness == parent or (math.isnan(parent) and math.isnan(es.parent_fitness))
    family = es.ask()
    es.tell(np.array(kids))
    got = es.parent_fitness
    assert got == after or (math.isnan(after) and math.isnan(got))
    if math.isnan(after):  # drifted to the last NaN child
        assert np.array_equal(es.parent, family[-1])
