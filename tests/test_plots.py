"""The fitness plot: every individual a dot, drawn in one go, thinned only past a cap."""

from __future__ import annotations

import numpy as np

from evobots.report.plots import MAX_DOTS, _dots, plot_fitness


def test_every_individual_is_a_dot_up_to_the_cap():
    gens = np.arange(50, dtype=float)
    pops = [np.full(4, g) for g in gens]
    xs, ys = _dots(gens, pops)
    assert len(xs) == 200 and np.array_equal(np.round(xs), np.repeat(gens, 4))
    assert np.array_equal(ys, np.repeat(gens, 4))  # each dot at its own generation
    big = np.arange(60_000, dtype=float)
    xs, ys = _dots(big, [np.zeros(5)] * len(big))
    assert MAX_DOTS // 2 < len(xs) <= MAX_DOTS
    assert xs.max() > 59_000 - 5  # spread over the whole run, not its start


def test_a_long_es_run_is_plotted(tmp_path):
    # 100,000 generations of a (1+4)-ES: one scatter call per generation took minutes.
    gens = 100_000
    rows = [{"generation": g, "best": 1.0, "mean": 0.5, "min": 0.0} for g in range(gens)]
    path = plot_fitness(rows, [np.array([0.1, 0.2, 0.3, 0.4])] * gens, tmp_path / "f.png")
    assert path.stat().st_size > 5000
