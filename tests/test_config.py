"""Config validation: bad values and unknown keys give one line and exit status 2."""

from __future__ import annotations

import pytest

from evobots.config import build_config, parse_set
from evobots.errors import UserError

from .conftest import cli


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--set", "ga.crossover_rate=1.7"], "ga.crossover_rate = 1.7: must be in [0, 1]"),
        (["--set", "ga.mutation_rate=-0.1"], "ga.mutation_rate = -0.1: must be in [0, 1]"),
        (["--set", "ga.population=1"], "ga.population = 1: must be in [2,"),
        (["--set", "ga.selection=best"], "must be one of roulette, tournament, truncation, rank"),
        (["--set", "ga.crossover=three_point"], "ga.crossover = 'three_point'"),
        (["--set", "ga.generation_gap=0"], "ga.generation_gap = 0: must be in (0, 1]"),
        (["--set", "ga.colour=red"], "ga.colour = 'red': unknown key (allowed: crossover,"),
        (["--set", "nonsense=1"], "nonsense = 1: unknown key"),
        (["--set", "nosection.key=1"], "nosection: unknown key (allowed: description, ga,"),
        (["--set", "onemax.bits=many"], "onemax.bits = 'many'"),
        (["--set", "ga.elitism=500"], "ga.elitism = 500: must be smaller than ga.population"),
        (["--set", "ga.generation_gap=0.001"], "ga.generation_gap = 0.001: replaces nobody"),
        (["--set", "ga.stagnation=-1"], "ga.stagnation = -1: must be >= 0"),
        (["--set", "ga.scaling=sigma"], "ga.scaling = 'sigma': must be one of none, linear"),
        (["--set", "ga.scaling_c=0.5"], "ga.scaling_c = 0.5: must be in [1, 100]"),
        (["--set", "ga.tournament_size=0"], "ga.tournament_size = 0: must be >= 1"),
        (["--set", "ga.target_fitness=lots"], "ga.target_fitness = 'lots'"),
        (["--set", "ga.mutations_per_generation=1.5"], "ga.mutations_per_generation = 1.5"),
        (["--set", "ga.population"], "expected key=value"),
        (["--seed", "-3"], "seed = -3: must be in [0,"),
    ],
)
def test_bad_values_give_one_line_and_status_2(args, needle, tmp_path):
    r = cli("run", "onemax", "--out", str(tmp_path / "r"), "--quiet", *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not (tmp_path / "r").exists()  # nothing half-made


def test_acceptance_crossover_rate_line():
    r = cli("run", "onemax", "--set", "ga.crossover_rate=1.7")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "crossover_rate" in r.stderr


def test_config_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('task = "onemax"\n[ga]\npopulation = 10\nmutation_rate = 3\n')
    r = cli("run", str(bad), "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    assert r.stderr.strip() == (f"evobots: error: {bad}: ga.mutation_rate = 3: must be in [0, 1]")
    broken = tmp_path / "broken.toml"
    broken.write_text("task = \n")
    r = cli("run", str(broken))
    assert r.returncode == 2 and "invalid TOML" in r.stderr and len(r.stderr.splitlines()) == 1
    r = cli("run", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "no such config file" in r.stderr
    r = cli("run", "no-such-preset")
    assert r.returncode == 2 and "unknown preset" in r.stderr
    notask = tmp_path / "notask.toml"
    notask.write_text("[ga]\npopulation = 10\n")
    r = cli("run", str(notask))
    assert r.returncode == 2 and "task: required" in r.stderr


def test_x_squared_initial_must_fit_in_its_bits(tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text('task = "x-squared"\n[x_squared]\nbits = 8\ninitial = [200, 300]\n')
    r = cli("run", str(bad), "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and not (tmp_path / "r").exists()
    assert r.stderr.strip() == (f"evobots: error: {bad}: x_squared.initial[1] = 300: "
                                "must be in [0, 255] (8 bits)")


def test_ga_keys_are_the_issues_shared_list():
    """Every task and preset shares these [ga] keys and choices; renaming one breaks them."""
    from typing import get_args

    from evobots.algorithms import GASettings

    fields = GASettings.model_fields
    assert set(fields) == {
        "population", "generations", "crossover_rate", "crossover", "mutation_rate",
        "mutations_per_generation", "selection", "tournament_size", "scaling", "scaling_c",
        "generation_gap", "elitism", "target_fitness", "stagnation",
        "mutation_probability",  # DEAP's mutpb, for the benchmark's like-for-like settings
    }
    choices = {k: set(get_args(fields[k].annotation)) for k in ("crossover", "selection",
                                                              "scaling")}
    assert choices == {"crossover": {"one_point", "two_point", "uniform"},
                       "selection": {"roulette", "tournament", "truncation", "rank"},
                       "scaling": {"none", "linear"}}
    assert fields["scaling_c"].default == 2.0


def test_set_values_are_parsed_as_toml():
    assert parse_set("ga.population=50") == (["ga", "population"], 50)
    assert parse_set("ga.crossover_rate=0.5") == (["ga", "crossover_rate"], 0.5)
    assert parse_set("x_squared.initial=[200, 86]") == (["x_squared", "initial"], [200, 86])
    assert parse_set("light.mode=fixed") == (["light", "mode"], "fixed")
    assert parse_set('a.b="quoted"') == (["a", "b"], "quoted")


def test_overrides_and_seed_apply():
    cfg, name = build_config("onemax", ["ga.population=12", "onemax.bits=30"], seed=9, workers=2)
    assert (cfg.ga.population, cfg.onemax.bits, cfg.seed, cfg.run.workers) == (12, 30, 9, 2)
    assert name == "onemax"
    with pytest.raises(UserError):
        build_config("onemax", ["ga.population=12", "ga.elitism=12"])


def test_every_preset_validates():
    from evobots.config import preset_names

    for name in preset_names():
        cfg, _ = build_config(name)
        assert cfg.task


@pytest.mark.parametrize("args, needle", [
    (["run"], "PRESET"),
    (["run", "x-squared", "--bogus"], "--bogus"),
    (["run", "x-squared", "--workers", "zero"], "--workers"),
    (["frobnicate"], "frobnicate"),
    (["behaviour", "B1", "--blocks", "nope"], "nope"),
])
def test_command_line_usage_errors_are_one_line(args, needle):
    r = cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_a_check_across_keys_blames_the_set_that_broke_it():
    with pytest.raises(UserError) as err:
        build_config("quadruped-sine", ["robot.knee_lower_deg=90"])
    assert str(err.value).startswith("--set: robot.knee_lower_deg = 90")
