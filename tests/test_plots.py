"""The fitness plot: every individual a dot, drawn in one go, thinned only past a cap."""

from __future__ import annotations

import numpy as np
from matplotlib.image import imread

from evobots.report.plots import MAX_DOTS, _dots, fitness_figure, plot_fitness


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


def test_a_long_es_run_is_plotted_in_one_go(tmp_path):
    # 100,000 generations of a (1+4)-ES: one scatter call per generation took minutes.
    gens = 100_000
    rows = [{"generation": g, "best": 1.0 + g / gens, "mean": 0.5, "min": 0.0}
            for g in range(gens)]
    fits = [np.array([0.1, 0.2, 0.3, 0.4]) + g / gens for g in range(gens)]
    fig = fitness_figure(rows, fits)
    (ax,) = fig.axes
    (dots,) = ax.collections  # every dot in one collection
    offsets = np.asarray(dots.get_offsets())
    assert MAX_DOTS // 2 < len(offsets) <= MAX_DOTS
    assert offsets[:, 0].min() < 1 and offsets[:, 0].max() > gens - 5  # the whole run
    assert set(np.round(offsets[:4, 1], 6)) == {0.1, 0.2, 0.3, 0.4}  # generation 0's four
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert sorted(lines) == ["max", "mean", "min"]
    assert [lines[k].get_color() for k in ("max", "mean", "min")] == ["red", "green", "blue"]
    assert all(len(line.get_xdata()) == gens for line in lines.values())  # never thinned
    assert lines["max"].get_ydata()[-1] == 1.0 + (gens - 1) / gens
    path = plot_fitness(rows, fits, tmp_path / "f.png")
    picture = imread(path)
    assert picture.shape[:2] == (495, 880)  # 8 x 4.5 inches at 110 dpi
    # The red max line is drawn: pure-ish red pixels.
    red = (picture[..., 0] > 0.9) & (picture[..., 1] < 0.2) & (picture[..., 2] < 0.2)
    assert red.sum() > 500
