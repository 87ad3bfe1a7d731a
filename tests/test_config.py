"""Config validation: bad values and unknown keys give one line and exit status 2."""

from __future__ import annotations

import pytest

from evobots.config import build_config, load_run_config, parse_set, run_config_header
from evobots.errors import UserError

from .conftest import read_history


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--set", "optimizer.crossover_rate=1.7"],
         "optimizer.crossover_rate = 1.7: must be in [0, 1]"),
        (["--set", "optimizer.mutation_rate=-0.1"],
         "optimizer.mutation_rate = -0.1: must be in [0, 1]"),
        (["--set", "optimizer.population=1"], "optimizer.population = 1: must be in [2,"),
        (["--set", "optimizer.selection=fittest"],
         "must be one of roulette, tournament, truncation, rank, best"),
        (["--set", "optimizer.crossover=three_point"], "optimizer.crossover = 'three_point'"),
        (["--set", "optimizer.generation_gap=0"],
         "optimizer.generation_gap = 0: must be in (0, 1]"),
        (["--set", "optimizer.colour=red"],
         "optimizer.colour = 'red': unknown key (allowed: crossover,"),
        (["--set", "nonsense=1"], "nonsense = 1: unknown key"),
        (["--set", "nosection.key=1"],
         "nosection: unknown key (allowed: description, environment, evaluator,"),
        (["--set", "onemax.bits=many"], "onemax.bits = 'many'"),
        (["--set", "optimizer.elitism=500"],
         "optimizer.elitism = 500: must be smaller than optimizer.population"),
        (["--set", "optimizer.generation_gap=0.001"],
         "optimizer.generation_gap = 0.001: replaces nobody"),
        (["--set", "optimizer.stagnation=-1"],
         "optimizer.stagnation = -1: must be in [0, 100000000]"),
        (["--set", "optimizer.scaling=sigma"],
         "optimizer.scaling = 'sigma': must be one of none, linear"),
        (["--set", "optimizer.scaling_c=0.5"], "optimizer.scaling_c = 0.5: must be in [1, 100]"),
        (["--set", "optimizer.tournament_size=0"],
         "optimizer.tournament_size = 0: must be in [1, 10000000]"),
        (["--set", "optimizer.target_fitness=lots"], "optimizer.target_fitness = 'lots'"),
        (["--set", "optimizer.mutations_per_generation=1.5"],
         "optimizer.mutations_per_generation = 1.5"),
        (["--set", "optimizer.population"], "expected key=value"),
        (["--seed", "-3"], "--seed: seed = -3: must be >= 0"),
        (["--seed", str(2**63)], "--seed: seed = 9223372036854775808: must be in [0, 92233"),
    ],
)
def test_bad_values_give_one_line_and_status_2(run_cli, args, needle, tmp_path):
    r = run_cli("run", "onemax", "--out", str(tmp_path / "r"), "--quiet", *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not (tmp_path / "r").exists()  # nothing half-made


def test_acceptance_crossover_rate_line(run_cli):
    r = run_cli("run", "onemax", "--set", "optimizer.crossover_rate=1.7")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "crossover_rate" in r.stderr


def test_config_file_errors_name_the_file(run_cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('environment = "onemax"\n[ga]\npopulation = 10\nmutation_rate = 3\n')
    r = run_cli("run", str(bad), "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    assert r.stderr.strip() == (f"evobots: error: {bad}: optimizer.mutation_rate = 3: must "
                                "be in [0, 1]")
    broken = tmp_path / "broken.toml"
    broken.write_text("environment = \n")
    r = run_cli("run", str(broken))
    assert r.returncode == 2 and "invalid TOML" in r.stderr and len(r.stderr.splitlines()) == 1
    r = run_cli("run", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "no such config file" in r.stderr
    r = run_cli("run", "no-such-preset")
    assert r.returncode == 2 and "unknown preset" in r.stderr
    notask = tmp_path / "notask.toml"
    notask.write_text("[ga]\npopulation = 10\n")
    r = run_cli("run", str(notask))
    assert r.returncode == 2 and "environment.kind: required" in r.stderr


def test_x_squared_initial_must_fit_in_its_bits(run_cli, tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text('environment = "x-squared"\n[x_squared]\nbits = 8\ninitial = [200, 300]\n')
    r = run_cli("run", str(bad), "--out", str(tmp_path / "r"))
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
        "scaling_range",  # seed 000's scaling: max - min fixed (docs/seed000.md)
        "generation_gap", "elitism", "target_fitness", "stagnation",
        "mutation_probability",  # DEAP's mutpb, for the benchmark's like-for-like settings
    }
    choices = {k: set(get_args(fields[k].annotation)) for k in ("crossover", "selection",
                                                              "scaling")}
    assert choices == {"crossover": {"one_point", "two_point", "uniform"},
                       "selection": {"roulette", "tournament", "truncation", "rank", "best"},
                       "scaling": {"none", "linear", "range"}}
    assert fields["scaling_c"].default == 2.0


def test_set_values_are_parsed_as_toml():
    assert parse_set("optimizer.population=50") == (["optimizer", "population"], 50)
    assert parse_set("optimizer.crossover_rate=0.5") == (["optimizer", "crossover_rate"], 0.5)
    assert parse_set("x_squared.initial=[200, 86]") == (["x_squared", "initial"], [200, 86])
    assert parse_set("light.mode=fixed") == (["light", "mode"], "fixed")
    assert parse_set('a.b="quoted"') == (["a", "b"], "quoted")


def test_overrides_and_seed_apply():
    cfg, name = build_config("onemax", ["optimizer.population=12", "onemax.bits=30"], seed=9,
                             workers=2)
    assert (cfg.optimizer.population, cfg.onemax.bits, cfg.seed, cfg.run.workers) == (12, 30, 9, 2)
    assert name == "onemax"
    with pytest.raises(UserError):
        build_config("onemax", ["optimizer.population=12", "optimizer.elitism=12"])


def test_every_preset_validates():
    from evobots.config import preset_names

    for name in preset_names():
        cfg, _ = build_config(name)
        assert cfg.environment.kind


@pytest.mark.parametrize("args, needle", [
    (["run"], "PRESET"),
    (["run", "x-squared", "--bogus"], "--bogus"),
    (["run", "x-squared", "--workers", "zero"], "--workers"),
    (["frobnicate"], "frobnicate"),
    (["behaviour", "B1", "--blocks", "nope"], "nope"),
])
def test_command_line_usage_errors_are_one_line(run_cli, args, needle):
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_a_check_across_keys_blames_the_set_that_broke_it():
    with pytest.raises(UserError) as err:
        build_config("quadruped-sine", ["robot.knee_lower_deg=90"])
    assert str(err.value).startswith("--set: robot.knee_lower_deg = 90")


def test_a_file_that_is_not_utf8_is_one_line(run_cli, tmp_path):
    bad = tmp_path / "b.toml"
    bad.write_bytes(b"\xff\xfe")
    r = run_cli("run", str(bad), "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and r.stdout == "" and not (tmp_path / "r").exists()
    assert r.stderr.strip() == f"evobots: error: {bad}: not UTF-8 text"
    run_config = tmp_path / "config.toml"  # as read back from a run directory
    run_config.write_bytes(b'environment = "onemax"\ndescription = "caf\xe9"\n')  # Latin-1
    with pytest.raises(UserError, match=r"^.*config\.toml: not UTF-8 text$"):
        load_run_config(run_config)


@pytest.mark.parametrize(("preset", "item", "line"), [
    ("light-seeker", "light.positions=[[1,2,3]]",
     "--set: light.positions[0] = [1, 2, 3]: tuple should have at most 2 items"),
    ("x-squared", 'x_squared.initial=["1100100x","01010110"]',
     "--set: x_squared.initial[0] = '1100100x': must be an integer in [0, 255] or a string "
     "of 8 bits"),
    ("light-seeker", "field.start=[9999, 1]",
     "--set: field.start = [9999, 1]: outside the 640x480 field"),
    # A parent check: the default lights no longer fit in a narrower field.
    ("light-seeker", "field.width=400",
     "--set: light.positions[0] = [430, 150]: outside the 400x480 field"),
    ("light-seeker", "light.bands=[1, 10]", "--set: light.bands[1] = 10: colour 10"),
    ("x-squared-inbreeding", "x_squared.bits=4",
     "--set: x_squared.initial[0] = 200: must be in [0, 15] (4 bits)"),
    # A check across keys names another key than the one set.
    ("x-squared-inbreeding", "optimizer.population=2",
     "--set: optimizer.elitism = 2: must be smaller than optimizer.population (2)"),
])
def test_every_error_of_a_set_value_blames_set(preset, item, line):
    with pytest.raises(UserError) as err:
        build_config(preset, [item])
    assert str(err.value).startswith(line), str(err.value)


def test_errors_of_the_file_are_not_blamed_on_an_unrelated_set(tmp_path):
    f = tmp_path / "ls.toml"
    f.write_text('environment = "light-field"\n[light]\npositions = [[10, 10], [700, 10]]\n')
    for item in ["optimizer.population=10", "light.mode=fixed", "field.heading=0"]:
        with pytest.raises(UserError) as err:
            build_config(str(f), [item])
        assert str(err.value).startswith(f"{f}: light.positions[1] = [700, 10]: outside")
    with pytest.raises(UserError, match=r"^--workers: run\.workers = 2000: must be in"):
        build_config("onemax", workers=2000)


def test_a_run_config_keeps_its_preset_name(tmp_path):
    import json

    from evobots.runs import RunLoop

    cfg, name = build_config("x-squared-inbreeding", ["optimizer.generations=5"])
    first = RunLoop.create(cfg, tmp_path / "a", preset=name)
    first.run()
    again, again_name = build_config(str(tmp_path / "a" / "config.toml"))
    assert again_name == "x-squared-inbreeding" and again == cfg
    RunLoop.create(again, tmp_path / "b", preset=again_name).run()
    best = [json.loads((tmp_path / d / "best.json").read_text()) for d in "ab"]
    assert best[0]["preset"] == best[1]["preset"] == "x-squared-inbreeding"
    history = [read_history(tmp_path / d / "history.csv") for d in "ab"]
    assert history[0] == history[1]
    # A file without the header is named by its stem; a header name that is no file name
    # (it names the default run directory) is ignored.
    plain = tmp_path / "mine.toml"
    plain.write_text('environment = "onemax"\n')
    assert build_config(str(plain))[1] == "mine"
    odd = tmp_path / "odd.toml"
    odd.write_text(run_config_header("../../etc") + 'environment = "onemax"\n')
    assert build_config(str(odd))[1] == "odd"


def test_a_file_named_like_a_preset_is_not_taken_for_it(tmp_path, monkeypatch):
    # The file would shadow the preset silently (while config.toml named the preset).
    monkeypatch.chdir(tmp_path)
    (tmp_path / "onemax").write_text('environment = "x-squared"\n')
    with pytest.raises(UserError) as err:
        build_config("onemax")
    assert str(err.value) == ("onemax: both a preset and a file here; give the file as "
                              "./onemax to use it, or run from another folder for the preset")
    config, _ = build_config("./onemax")
    assert config.environment.kind == "x-squared"
