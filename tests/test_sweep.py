"""Sweeps: the grid of runs, the thesis's tables, reruns that skip finished runs."""

from __future__ import annotations

import csv
import json

import pytest

from evobots import cli
from evobots.config import build_config
from evobots.errors import UserError
from evobots.runs.sweep import load_sweep, run_sweep, sweep_names

SWEEP = """
description = "OneMax at two mutation rates"
base = "onemax"
seeds = 2
name = "{rate}Bits{seed:02d}"
baseline = "Low"

[set]
"onemax.bits" = 24
"ga.population" = 10
"ga.generations" = 4

[axes.rate]
Low = { "ga.mutation_rate" = 0.01 }
High = { "ga.mutation_rate" = 0.2 }

[quick]
"ga.generations" = 2
"""


@pytest.fixture
def sweep_file(tmp_path):
    path = tmp_path / "rates.toml"
    path.write_text(SWEEP)
    return path


def test_a_sweep_runs_every_cell_and_writes_the_thesis_table(sweep_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["sweep", str(sweep_file), "--out", str(out)]) == 0
    names = ["LowBits01", "LowBits02", "HighBits01", "HighBits02"]
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(names)
    md = (out / "table.md").read_text().splitlines()
    assert md[2] == "| Run | Max Fitness | Note |"
    assert [line.split(" | ")[0].strip("| ") for line in md[4:]] == names
    rows = list(csv.DictReader((out / "table.csv").open()))
    assert [r["Run"] for r in rows] == names and all(r["Generations"] == "4" for r in rows)
    assert (out / "fitness.png").stat().st_size > 5000
    # Each cell is the run its config names: seed 2 of the "High" value, say.
    config, _ = build_config(str(out / "HighBits02" / "config.toml"))
    assert (config.seed, config.optimizer.mutation_rate, config.onemax.bits) == (2, 0.2, 24)
    capsys.readouterr()
    # Again: nothing runs, the table is the same.
    before = {n: (out / n / "history.csv").read_bytes() for n in names}
    assert cli.main(["sweep", str(sweep_file), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("finished before, skipped") == 4 and "running" not in err
    assert {n: (out / n / "history.csv").read_bytes() for n in names} == before


def test_an_unfinished_run_is_resumed_and_seeds_and_quick_apply(sweep_file, tmp_path,
                                                                capsys):
    out = tmp_path / "out"
    sweep = load_sweep(str(sweep_file))
    cells = sweep.cells(seeds=1, quick=True)
    assert [c.name for c in cells] == ["LowBits01", "HighBits01"]
    assert cells[0].overrides["ga.generations"] == 2
    run_sweep(sweep, out, seeds=1, quick=True)
    (out / "HighBits01" / "best.json").unlink()  # as if killed while writing its outputs
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--seeds", "1",
                     "--quick"]) == 0
    err = capsys.readouterr().err
    assert "LowBits01: finished before" in err and "HighBits01: resuming" in err
    assert (out / "HighBits01" / "best.json").exists()


@pytest.mark.parametrize("text, message", [
    ("base = 'onemax'\nname = '{seed}'\n[axes.a]\n", "axes.a: give at least one value"),
    ("base = 'onemax'\nname = 'same'\n", "gives two runs the name 'same'"),
    ("base = 'onemax'\nname = '{nope}{seed}'\n", "name = '{nope}{seed}'"),
    ("base = 'onemax'\ncolour = 'red'\n", "colour = 'red': unknown key"),
    ("base = 'onemax'\n[set]\n'ga.population' = 1\n",
     "bad.toml: run 01: optimizer.population = 1: must be in"),
    ("seeds = 2\n", "base: required key is missing"),
])
def test_a_bad_sweep_file_is_one_line_before_any_run(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_every_named_sweep_assembles_its_runs():
    """The thesis's matrix (seed 002, chapter 4) and seed 001's Table 1: every cell of every
    named sweep is a valid config, named as the thesis names its runs."""
    names = sweep_names()
    # Chapter 4's ten, and the seeds' future work (thesis chapter 5's symmetry, seed
    # 001's variable worlds, bodies and brains, the reality gap: 5 seeds a cell).
    future = {"thesis-symmetry", "thesis-sensor-morphology", "variable-worlds",
              "bodies-and-brains", "reality-gap"}
    assert len([n for n in names if n.startswith("thesis-") and n not in future]) == 10
    assert future <= set(names)
    assert "creature-table1" in names
    assert len(load_sweep("creature-table1").cells()) == 8 * 3
    for name in names:
        sweep = load_sweep(name)
        cells = sweep.cells()
        assert sweep.run_count() == len(cells)  # what --max-runs compares, counted ahead
        assert len({c.seed for c in cells}) == (5 if name in future else 3)
        for c in cells:
            build_config(sweep.spec.base, seed=c.seed, overrides=c.overrides)
        quick = sweep.cells(quick=True)
        assert all(c.overrides["optimizer.generations"] <= 3 for c in quick)
    # Table 4.2's names, its stairs rows included (seed 002, 4.2.2 and 4.7.1).
    nf = [c.name for c in load_sweep("thesis-node-functions").cells()]
    assert len(nf) == 18 and nf[:3] == ["Basic01", "Basic02", "Basic03"]
    assert "SineCos02" in nf and "Logarithm03" in nf and "Stairs03" in nf
    assert "SineCosFunc02" in [c.name for c in load_sweep("thesis-anti-cheat").cells()]
    with pytest.raises(UserError, match="unknown sweep 'nope'"):
        load_sweep("nope")


STUDY = """
description = "OneMax study: paired population and mutation x crossover rate"
base = "onemax"
seeds = 3
name = "p{population}-m{mutation_rate}-x{crossover_rate}-{seed:02d}"
table = "cells"

[set]
"onemax.bits" = 24
"ga.generations" = 3
"ga.elitism" = 0

[grid]
"ga.crossover_rate" = [0.5, 0.7]

[zip]
"ga.population" = [6, 12]
"ga.mutation_rate" = [0.02, 0.2]

[columns]
"Population Size" = "ga.population"
"Mutation Rate" = "ga.mutation_rate"
"Crossover Rate" = "ga.crossover_rate"

[[plots]]
x = "ga.population"
lines = "ga.mutation_rate"

[[plots]]
x = "ga.crossover_rate"
lines = "ga.population"
"""


def test_zipped_axes_cross_the_grid_and_the_cell_table_averages_the_seeds(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    sweep = load_sweep(str(path))
    cells = sweep.cells()
    # 2 crossover rates x 2 (population, mutation) pairs x 3 seeds; pairs never mix.
    assert len(cells) == 12
    assert {(c.overrides["ga.population"], c.overrides["ga.mutation_rate"]) for c in cells} \
        == {(6, 0.02), (12, 0.2)}
    out = tmp_path / "out"
    written = run_sweep(sweep, out)
    md = (out / "table.md").read_text().splitlines()
    assert md[2].startswith("| Population Size | Mutation Rate | Crossover Rate | "
                            "Average Best Fitness | 95% CI |")
    body = md[4:]
    assert len(body) == 4
    rows = list(csv.DictReader((out / "table.csv").open()))
    for r in rows:
        # The average is the mean of the three seeds' best fitness, inside its interval.
        runs = [f"p{r['Population Size']}-m{r['Mutation Rate']}-x{r['Crossover Rate']}-0{s}"
                for s in (1, 2, 3)]
        best = [max(float(h["best"]) for h in csv.DictReader((out / n / "history.csv").open()))
                for n in runs]
        mean = sum(best) / 3
        assert float(r["Average Best Fitness"]) == pytest.approx(mean)
        assert float(r["CI Low"]) <= mean <= float(r["CI High"])
    pngs = {p.name for p in written if p.suffix == ".png"}
    assert {"fitness-vs-population.png", "fitness-vs-crossover-rate.png"} <= pngs
    assert all((out / n).stat().st_size > 5000 for n in pngs)


@pytest.mark.parametrize("extra, message", [
    ('[zip]\n"ga.population" = [6, 12]\n"ga.mutation_rate" = [0.1]\n', "as many values"),
    ('[columns]\n"Size" = "ga.nope"\n', "columns.Size"),
    ('[[plots]]\nx = "ga.nope"\n', "plots[0].x"),
    ('metrics = ["best", "speed"]\n', "metrics[1] = 'speed': must be one of best, "),
])
def test_bad_study_files_get_one_line_naming_the_key(tmp_path, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text('base = "onemax"\n' + extra)
    with pytest.raises(UserError) as e:
        load_sweep(str(path))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_cell_labels_and_sweep_json_are_there_before_the_first_run(sweep_file, tmp_path):
    from evobots.registry import EXECUTORS
    from evobots.runs.executors import LocalExecutor

    class Peeking(LocalExecutor):
        record: dict = {}

        def run(self, jobs, done, start=None):
            if not Peeking.record:
                Peeking.record = json.loads((out / "sweep.json").read_text())
            super().run(jobs, done, start)

    EXECUTORS.register("peeking", Peeking)
    out = tmp_path / "out"
    sweep = load_sweep(str(sweep_file))
    run_sweep(sweep, out, seeds=1, quick=True, executor="peeking")
    assert Peeking.record == json.loads((out / "sweep.json").read_text())
    assert Peeking.record["label"] == "rates" and Peeking.record["metrics"] == ["best"]
    assert [(c["run"], c["cell"], c["seed"]) for c in Peeking.record["cells"]] == [
        ("LowBits01", "Low", 1), ("HighBits01", "High", 1)]
    assert Peeking.record["cells"][1]["overrides"]["ga.mutation_rate"] == 0.2
    # Several labels: key=value in the order the run name shows them.
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    labels = {c.cell_label for c in load_sweep(str(path)).cells()}
    assert "population=6, mutation_rate=0.02, crossover_rate=0.5" in labels
    assert len(labels) == 4


def test_failed_runs_get_their_note_and_count_in_no_average(sweep_file, tmp_path):
    from evobots.runs.sweep import write_outputs

    out = tmp_path / "out"
    sweep = load_sweep(str(sweep_file))
    cells = sweep.cells()
    run_sweep(sweep, out)
    write_outputs(sweep, out, cells, {"LowBits01": "ValueError: boom"})
    md = (out / "table.md").read_text()
    assert "| failed: ValueError: boom |" in md.splitlines()[4]
    by_cells = sweep.__class__(sweep.spec.model_copy(update={"table": "cells"}),
                               sweep.source, sweep.label)
    write_outputs(by_cells, out, cells, {"LowBits01": "ValueError: boom"})
    rows = list(csv.DictReader((out / "table.csv").open()))
    low = json.loads((out / "LowBits02" / "best.json").read_text())["fitness"]
    assert float(rows[0]["Average Best Fitness"]) == low and rows[0]["Note"].endswith(
        "1 failed")


def test_fitness_png_gives_each_cell_one_colour_and_its_seeds_share_it():
    from evobots.runs.sweep_tables import PALETTE, curve_styles

    # A [grid] sweep (no [axes]): every cell its own colour, headed as in [columns].
    sweep = load_sweep("thesis-sensor-morphology")
    styles = curve_styles(sweep, sweep.cells())
    assert set(styles.values()) == {("Sensors evolve False", PALETTE[0]),
                                    ("Sensors evolve True", PALETTE[1])}
    assert styles["True-01"] == styles["True-05"] != styles["False-01"]
    # Ten cells of two axes: ten colours, one per (legs, reward) pair.
    sweep = load_sweep("thesis-symmetry")
    styles = curve_styles(sweep, sweep.cells())
    assert len(set(styles.values())) == 10 == len({c for _, c in styles.values()})
    assert styles["trot-w0.5-01"] == styles["trot-w0.5-03"] != styles["trot-w0-01"]
    assert styles["trot-w0.5-01"][0] == "Legs trot, Symmetry reward 0.5"
    # A [zip] axis's paired values name one cell together.
    sweep = load_sweep("creature-table1")
    styles = curve_styles(sweep, sweep.cells())
    assert len(set(styles.values())) == 8
    assert styles["pop20-mut0.2-xo0.7-01"][0] == \
        "Crossover Rate 0.7, Population Size 20, Mutation Rate 0.2"
    # A lone axis without a heading is its values.
    sweep = load_sweep("thesis-node-functions")
    assert {label for label, _ in curve_styles(sweep, sweep.cells()).values()} == \
        set(sweep.spec.axes["functions"])


def test_fitness_png_colours_the_first_axis_when_the_cells_outnumber_the_colours(tmp_path):
    from evobots.runs.sweep_tables import PALETTE, curve_styles

    path = tmp_path / "wide.toml"
    bits = ", ".join(str(8 + i) for i in range(len(PALETTE)))
    path.write_text(SWEEP.replace("{rate}Bits", "{rate}Bits{bits}-")
                    + f'\n[grid]\n"onemax.bits" = [{bits}]\n')
    sweep = load_sweep(str(path))
    cells = sweep.cells()
    assert len({c.group for c in cells}) == 2 * len(PALETTE)
    styles = curve_styles(sweep, cells)
    assert set(styles.values()) == {("Low", PALETTE[0]), ("High", PALETTE[1])}
