"""Every part is picked the same way, by a ``kind`` in its own section; configs of the
earlier form still load, and a part can be swapped on any preset."""

from __future__ import annotations

import tomllib
from typing import ClassVar

import numpy as np
import pytest
from pydantic import Field

import evobots
from evobots.config import build_config, load_run_config, to_toml, upgrade, validate
from evobots.errors import UserError
from evobots.problem import Environment, EvalResult
from evobots.registry import ENVIRONMENTS
from evobots.settings import Section

OLD = """environment = "onemax"
optimizer = "es"
seed = 3
[es]
population = 5
generations = 7
[onemax]
bits = 16
[run]
evaluator = "serial"
store = "dir"
workers = 1
"""


def test_a_config_of_the_earlier_form_is_today_s_and_written_so(tmp_path):
    old = validate(tomllib.loads(OLD), "old.toml")
    new = validate({"seed": 3, "environment": {"kind": "onemax"},
                    "optimizer": {"kind": "es", "population": 5, "generations": 7},
                    "onemax": {"bits": 16}, "evaluator": {"kind": "serial"},
                    "store": {"kind": "dir"}, "run": {"workers": 1}}, "new")
    assert old == new
    assert (old.environment.kind, old.optimizer.kind, old.evaluator.kind) == (
        "onemax", "es", "serial")
    written = tomllib.loads(to_toml(old))
    assert written["optimizer"] == {"kind": "es", **{k: v for k, v in written["optimizer"].items()
                                                     if k != "kind"}}
    assert "es" not in written and "evaluator" not in written["run"]
    assert written["environment"] == {"kind": "onemax"}
    # A run directory of the earlier form opens as today's.
    (tmp_path / "config.toml").write_text("# evobots run config (fully resolved); preset: "
                                          "onemax\n" + OLD)
    config, preset = load_run_config(tmp_path / "config.toml")
    assert config == old and preset == "onemax"


def test_old_keys_on_the_command_line_reach_today_s_sections():
    config, _ = build_config("quadruped-sine-ga", ["ga.population=7", "run.evaluator=pool"])
    assert (config.optimizer.population, config.evaluator.kind) == (7, "pool")
    with pytest.raises(UserError, match=r"^--set: optimizer.population = 1: must be in"):
        build_config("quadruped-sine-ga", ["ga.population=1"])
    with pytest.raises(UserError, match=r"es.population: the optimizer is ga \(optimizer.kind\)"):
        build_config("quadruped-sine-ga", ["es.population=3"])


def test_set_kind_swaps_the_optimizer_of_any_preset_and_keeps_only_its_keys():
    config, _ = build_config("quadruped-sine-ga", ["optimizer.kind=cma-es"])
    preset, _ = build_config("quadruped-sine-ga")
    assert config.optimizer.kind == "cma-es"
    # Keys both have stay (population, generations); the GA's own tuning goes.
    assert (config.optimizer.population, config.optimizer.generations) == (
        preset.optimizer.population, preset.optimizer.generations)
    assert config.optimizer.sigma == 0.3 and "crossover_rate" not in to_toml(config)
    # A key given with the swap is checked against the new kind.
    with pytest.raises(UserError, match=r"^--set: optimizer.crossover_rate = 0.5: unknown key"):
        build_config("quadruped-sine-ga", ["optimizer.kind=cma-es", "optimizer.crossover_rate=0.5"])
    es, _ = build_config("cgp-parity3", ["optimizer.kind=ga"])
    assert es.optimizer.kind == "ga" and es.optimizer.population == 4
    # A file of the earlier form swaps as well: its [es] keys were the old kind's.
    old = tomllib.loads(OLD)
    swapped = validate(old | {"optimizer": "ga"}, "old.toml", {"optimizer": "--set"})
    assert swapped.optimizer.kind == "ga" and swapped.optimizer.population == 100
    with pytest.raises(UserError, match="optimizer.kind = 'nope': must be one of cma-es, "
                                        "cma-me, es, ga, map-elites"):
        build_config("quadruped-sine-ga", ["optimizer.kind=nope"])


def test_cma_es_on_genes_that_are_not_real_is_one_line():
    config, _ = build_config("cgp-parity3", ["optimizer.kind=cma-es"])
    from evobots.runs.experiment import Experiment

    with pytest.raises(UserError, match="optimizer.kind = 'cma-es' needs fixed-length real "
                                        "genes with bounds; CGPSpace has none"):
        Experiment.assemble(config)


def test_upgrade_leaves_today_s_form_alone():
    data = {"environment": {"kind": "onemax"}, "optimizer": {"kind": "ga", "population": 9}}
    again, keys = upgrade(data, "x", {"optimizer.population": "--set"})
    assert again == data and again is not data and keys == {"optimizer.population": "--set"}


class _RunSection(Section):
    fast: bool = True


class _Clashing(Environment):
    class Settings(Section):
        run: _RunSection = Field(default_factory=_RunSection)  # type: ignore[arg-type]

    dynamic: ClassVar[bool] = False

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        return EvalResult(np.zeros(len(genomes)))


def test_an_environment_section_named_like_a_core_one_is_refused():
    ENVIRONMENTS.register("test-clashing", _Clashing)
    with pytest.raises(UserError, match="environment test-clashing: its section 'run' has "
                                        "the name of a core section"):
        validate({"environment": {"kind": "test-clashing"}}, "t")


def test_physics_has_one_name_in_every_environment():
    quad, _ = build_config("quadruped-sine", ["physics.backend=pybullet"])
    assert quad.physics.engine == "pybullet"  # the quadruped's earlier key
    creature, _ = build_config("creature-walk", ["sim.seconds=1.5", "sim.engine=pybullet"])
    assert (creature.physics.seconds, creature.physics.engine) == (1.5, "pybullet")
    old = validate({"environment": "creature", "sim": {"mode": "compat"}}, "old.toml")
    assert old.physics.mode == "compat" and "[physics]" in to_toml(old)
    with pytest.raises(UserError, match=r"physics.engine = 'ode': must be one of mujoco, "
                                        r"pybullet"):
        build_config("quadruped-sine", ["physics.engine=ode"])


def test_a_checkpoint_recording_the_earlier_form_resumes_and_still_catches_edits(run_cli,
                                                                                tmp_path):
    """A run checkpointed by an earlier evobots records its config in the earlier form
    (``environment = "onemax"``, ``[es]``), hashed so: resuming it with today's evobots
    translates the record first, and a real edit is still named."""
    import hashlib
    import json

    from evobots.runs.config_record import config_record
    from evobots.runs.store import RunStore

    run = tmp_path / "r"
    (tmp_path / "old.toml").write_text(OLD)
    assert run_cli("run", str(tmp_path / "old.toml"), "--out", str(run),
                   "--quiet").returncode == 0
    store = RunStore(run)
    state = store.load_checkpoint()
    assert state is not None
    state.pop("format")
    today = config_record(load_run_config(store.config)[0])[0]
    earlier = {k: v for k, v in today.items() if k not in ("environment", "optimizer")}
    earlier |= {"environment": "onemax", "optimizer": "es",
                "es": {k: v for k, v in today["optimizer"].items() if k != "kind"}}

    def record(data):
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        state["config"], state["config_sha256"] = data, hashlib.sha256(text.encode()).hexdigest()
        store.save_checkpoint(state)

    record(earlier)
    assert state["config_sha256"] != config_record(load_run_config(store.config)[0])[1]
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 0, r.stderr
    record(earlier | {"onemax": {"bits": 17}})
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "onemax.bits changed from 17 to 16 since the run started" in r.stderr


def test_quick_applies_the_config_s_quick_table_before_the_command_line(tmp_path, run_cli):
    full, _ = build_config("quadruped-sine-ga")
    quick, _ = build_config("quadruped-sine-ga", ["optimizer.population=12"], quick=True)
    assert (full.optimizer.generations, full.physics.seconds) == (60, 7.0)
    assert (quick.optimizer.generations, quick.physics.seconds) == (2, 1.0)
    assert quick.optimizer.population == 12  # --set wins over [quick]
    # A file's [quick] too, in either config form; without --quick it is left out.
    (tmp_path / "old.toml").write_text(OLD + '[quick]\n"optimizer.generations" = 2\n')
    assert build_config(str(tmp_path / "old.toml"))[0].optimizer.generations == 7
    assert build_config(str(tmp_path / "old.toml"), quick=True)[0].optimizer.generations == 2
    (tmp_path / "bad.toml").write_text(OLD + '[quick]\n"optimizer.population" = 0\n')
    with pytest.raises(UserError, match=r"bad.toml \[quick\]: optimizer.population = 0"):
        build_config(str(tmp_path / "bad.toml"), quick=True)
    (tmp_path / "none.toml").write_text(OLD)
    with pytest.raises(UserError, match=r"none.toml: has no \[quick\] table"):
        build_config(str(tmp_path / "none.toml"), quick=True)
    r = run_cli("run", "x-squared", "--quick", "--out", str(tmp_path / "x"), "--quiet")
    assert r.returncode == 0, r.stderr
    written = tomllib.loads((tmp_path / "x" / "config.toml").read_text())
    assert written["optimizer"]["generations"] == 5 and "quick" not in written
    assert evobots.open_run(tmp_path / "x").config == build_config("x-squared", quick=True)[0]


def test_every_preset_has_a_quick_table_that_makes_it_small():
    from evobots.config import preset_names

    for name in preset_names():
        full, quick = build_config(name)[0], build_config(name, quick=True)[0]
        assert quick.optimizer.generations < full.optimizer.generations, name


def test_validating_a_preset_s_raw_data_leaves_its_quick_table_out():
    from evobots.config import load_source

    data, source = load_source("quadruped-sine")
    assert "quick" in data
    assert validate(data, source) == build_config("quadruped-sine")[0]
