"""Compat mode on PyBullet is the coursework framework's run (seed 001), position for position.

The fixtures in ``tests/fixtures/framework/`` are trajectories the framework's own code printed
(``benchmarks/creature_fidelity.py --record``: its ``Simulation.run_creature`` on flat ground,
its ``cw-envt.py`` arena and ``gaussian_pyramid`` mesh for the mountain), with the DNA and the
gene spec of the copy each ran under; the framework itself is not needed here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from evobots.cli import main
from evobots.config import build_config
from evobots.errors import installed
from evobots.genomes.creature import GENE_SPEC_VARIANTS, gene_scales
from evobots.robots.framework import FrameworkMotors, framework_body
from evobots.runs.experiment import build_environment
from evobots.sim.dna_csv import write_dna_csv
from evobots.sim.framework_mountain import FrameworkMountain, pnoise2

FIXTURES = Path(__file__).parent / "fixtures" / "framework"
CASES = sorted(FIXTURES.glob("*.npz"))
#: The tests that run creatures on PyBullet, an extra; the others run without it.
needs_pybullet = pytest.mark.skipif(not installed("pybullet"),
                                    reason="needs the pybullet extra")


def _fixture(path: Path) -> tuple[np.ndarray, str, str, np.ndarray, float]:
    with np.load(path, allow_pickle=False) as f:
        return (f["dna"], str(f["spec"]), str(f["ground"]), f["positions"],
                float(f["figure"]))


def _env(spec: str, ground: str, *sets: str):
    config, _ = build_config("creature-climb", [
        "physics.engine='pybullet'", "physics.mode='compat'", f"dna.gene_spec='{spec}'",
        f"terrain.kind='{'flat' if ground == 'flat' else 'framework-mountain'}'", *sets])
    return build_environment(config)


def test_the_fixtures_cover_both_grounds_and_several_specs():
    seen = [_fixture(c)[1:3] for c in CASES]
    assert {g for _, g in seen} == {"flat", "mountain"}
    assert len({s for s, _ in seen}) >= 3


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
@needs_pybullet
def test_compat_on_pybullet_repeats_the_frameworks_trajectory(case):
    dna, spec, ground, theirs, figure = _fixture(case)
    env = _env(spec, ground)
    world = env.framework_world(env.space.from_genes(dna), np.zeros(3, np.int64))
    run = world.run(env.settings.physics.seconds)
    env.close()
    assert run.positions.shape == theirs.shape == (2400, 3)
    np.testing.assert_allclose(run.positions, theirs, rtol=0, atol=1e-9)
    ours = run.distance if ground == "flat" else float(run.positions[-1, 2])
    assert ours == pytest.approx(figure, abs=1e-9)


@needs_pybullet
def test_evaluate_prints_the_frameworks_own_distance(tmp_path, capsys):
    case = FIXTURES / "flat-random-2_3-0.npz"
    dna, spec, _, _, figure = _fixture(case)
    csv = write_dna_csv(dna, tmp_path / "elite_0.csv")
    assert main(["import-dna", str(csv), "--gene-spec", spec, "--out", str(tmp_path / "d"),
                 "--engine", "pybullet", "--mode", "compat", "--terrain", "flat",
                 "--fitness", "framework-distance", "--set", "run.video=false"]) == 0
    assert main(["evaluate", str(tmp_path / "d"), "--engine", "pybullet", "--mode",
                 "compat", "--terrain", "flat"]) == 0
    out = capsys.readouterr().out
    assert f"gene spec {spec}" in out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("framework"))
    assert float(line.split()[1]) == pytest.approx(figure, abs=1e-12)
    best = json.loads((tmp_path / "d" / "best.json").read_text())
    assert best["info"]["gene_spec"] == spec
    assert json.loads((tmp_path / "d" / "dna.csv.json").read_text()) == {"gene_spec": spec}


@needs_pybullet
def test_evaluate_of_an_imported_file_prints_run_creatures_distance(tmp_path, capsys):
    # As a user would: import a framework elite under its copy's spec, evaluate it in
    # compat on PyBullet on the run's own terrain (a mountain): the figure the framework's
    # run_creature gives for the file is printed too.
    dna, spec, _, _, figure = _fixture(FIXTURES / "flat-jieoi-0_elite.csv.npz")
    csv = write_dna_csv(dna, tmp_path / "0_elite.csv")
    assert main(["import-dna", str(csv), "--gene-spec", spec, "--out", str(tmp_path / "d"),
                 "--set", "physics.seconds=0.5"]) == 0
    assert main(["evaluate", str(tmp_path / "d"), "--engine", "pybullet", "--mode", "compat",
                 "--set", "physics.seconds=10"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("run_creature"))
    assert float(line.split()[1]) == figure
    assert "--terrain framework-mountain" in out


def test_a_csv_without_a_spec_says_which_spec_it_assumed(tmp_path, capsys):
    csv = write_dna_csv(np.full((2, 17), 0.3), tmp_path / "elite_3.csv")
    assert main(["evaluate", str(csv), "--set", "physics.seconds=0.3"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "assuming gene spec 1/4" in first and "does not record" in first
    # A spec given with --set is no assumption either.
    assert main(["evaluate", str(csv), "--set", "physics.seconds=0.3", "--set",
                 'dna.gene_spec="2/2"']) == 0
    out = capsys.readouterr().out
    assert "assuming" not in out and "gene spec 2/2" in out
    # A spec beside the file (as an evobots export writes it) is read instead.
    write_dna_csv(np.full((2, 17), 0.3), csv, "2/3")
    assert main(["evaluate", str(csv), "--set", "physics.seconds=0.3"]) == 0
    out = capsys.readouterr().out
    assert "assuming" not in out and "gene spec 2/3" in out


def test_an_unknown_gene_spec_is_one_line(capsys):
    assert main(["evaluate", str(Path(__file__).parent / "fixtures" / "elite_3genes.csv"),
                 "--gene-spec", "3/5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "dna.gene_spec" in err and "3/5" in err


def test_gene_specs_scale_only_what_they_name():
    from evobots.genomes.creature import GENE_INDEX

    common = gene_scales("1/4")
    for name, table in GENE_SPEC_VARIANTS.items():
        s = gene_scales(name)
        changed = {i for i in range(17) if s[i] != common[i]}
        assert changed == {GENE_INDEX[k] for k in table}, name
        assert all(s[GENE_INDEX[k]] == v for k, v in table.items())
    assert gene_scales({"link-length": 2.0, "link-recurrence": 3.0}).tolist() == \
        gene_scales("2/3").tolist()
    with pytest.raises(ValueError, match="no gene 'link-size'"):
        gene_scales({"link-size": 2.0})


def test_the_framework_urdf_keeps_tiny_links_and_the_frameworks_names():
    dna = np.full((3, 17), 0.2)
    dna[0, 1] = dna[0, 2] = 0.0066  # a 6.6 mm root: the framework keeps it so
    body = framework_body(dna)
    assert 'length="0.0066"' in body.urdf and 'radius="0.0066"' in body.urdf
    assert body.names[0] == "0" and all(n[0] in "12" for n in body.names[1:])
    assert body.urdf.startswith('<?xml version="1.0"?><robot name="pepe">')
    assert body.urdf.count("<joint ") == len(body.links) - 1
    assert 'iyx="0"' in body.urdf  # the framework's own typo, kept


def test_framework_motors_step_their_phase_as_the_framework_does():
    m = FrameworkMotors((True, False), (2.0, 0.7))
    phase = [0.0, 0.0]
    for _ in range(50):
        out = m.output()
        phase = [(ph + f) % (np.pi * 2) for ph, f in zip(phase, (2.0, 0.7), strict=True)]
        assert out == [1.0 if phase[0] < np.pi else -1.0, float(np.sin(phase[1]))]


def test_the_framework_mountain_is_the_coursework_mesh():
    m = FrameworkMountain()
    v, f = m.vertices(), m.faces()
    assert (len(v), len(f)) == (800, 2204)
    # Values the coursework's gaussian_pyramid.obj holds (its first vertices).
    assert v[0] == (-5.0, -5.0, 0.5608826201105817)
    assert v[1] == (-5.0, -4.5, 0.8530062366040179)
    assert m.obj().startswith("v -5.0 -5.0 0.5608826201105817\nv -5.0 -4.5 0.8530062366040179\n")
    assert pnoise2(-2.5, -2.5) == 0.25
    # The hull's top: its apex is the highest vertex, lowered with the mesh to z = -1.
    top = max(z for _, _, z in v)
    xs, ys = np.array([0.0, 0.25, 7.0]), np.array([0.0, 0.0, 7.0])
    h = m.hull_heights(xs, ys)
    assert h[0] <= top - 1.0 + 1e-9 and h[0] > top - 1.6
    assert h[2] == -np.inf


def test_the_framework_mountain_terrain_holds_the_hull():
    env = _env("1/4", "mountain")
    t = env.terrain()
    env.close()
    assert t.name == "framework-mountain" and t.start == (5.0, -4.0) and t.start_z == 1.0
    assert t.heightfield is not None
    h = t.ground_height(np.array([0.0, 5.0, -9.0]), np.array([0.0, -4.0, 9.0]))
    assert 2.5 < h[0] < 4.5 and 0.0 <= h[1] < 0.5 and h[2] == 0.0


def test_compat_on_pybullet_refuses_settings_the_framework_has_no_room_for():
    from evobots.errors import UserError

    env = _env("1/4", "flat", "physics.timestep=0.002")
    with pytest.raises(UserError, match="physics.timestep"):
        env.physics  # noqa: B018
    env.close()


def _dna_with_repeated_framework_names() -> np.ndarray:
    from evobots.robots.creature import decode_dna, expand_links
    from evobots.robots.framework import framework_names

    rng = np.random.default_rng(0)
    while True:  # twelve genes with few copies: "1" + "12" and "11" + "2" both happen
        dna = rng.random((12, 17))
        dna[:, 3] = rng.random(12) * 0.3
        links, total = expand_links(decode_dna(dna), 64)
        names = framework_names(links)
        if total <= 64 and len(set(names)) < len(names):
            return dna


@needs_pybullet
def test_a_body_whose_framework_names_repeat_still_runs_and_says_so():
    # PyBullet refuses such a URDF ("Link name is not unique"): the framework itself
    # would stop; compat runs it with unique names and notes it.
    dna = _dna_with_repeated_framework_names()
    body = framework_body(dna)
    assert body.duplicate_names and len(set(body.names)) == len(body.names)
    env = _env("1/4", "flat", "physics.seconds=0.5", "dna.max_genes=12")
    result = env.evaluate(env.space.from_genes(dna)[None], np.zeros((1, 3), np.int64))
    env.close()
    info = result.info[0]
    assert any("link names repeat" in n for n in info["notes"])
    assert info["links"] == len(body.links) and result.fitness[0] >= 0
