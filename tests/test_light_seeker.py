"""Seed 000's light-seeking Scout: field, fitness, simulator, light modes, LASM, CLI, science."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from evobots.config import build_config
from evobots.controllers.blocks import EXAMPLE, LIGHT_GA, SCOUT_ROM, expand, parse_behaviour
from evobots.environments.light_field import UNSEEN_POSITION, run_strings
from evobots.problem import Champion, eval_keys
from evobots.report.lasm import lasm_program
from evobots.report.render import render
from evobots.runs.experiment import step_together
from evobots.runs.run_loop import RunLoop
from evobots.sim.field2d import EGA_RGB, PATH_CODE, Arena, World, path_fitness

from .conftest import make_task, read_history

ROOT = Path(__file__).resolve().parents[1]
START = (320.0, 240.0)


def _task(*sets: str, seed: int = 0, preset: str = "light-seeker"):
    return make_task(preset, *sets, seed=seed)


def _genes(text: str, blocks=LIGHT_GA) -> np.ndarray:
    return np.asarray(expand(parse_behaviour(text, blocks)), dtype=np.int64) - 1


def _run(text: str, lights, blocks=LIGHT_GA, world: World | None = None, randoms=None):
    arena = Arena(world or World(), tuple(lights))
    g = _genes(text, blocks)
    rows = np.repeat(g[None], len(lights), axis=0)
    return run_strings(blocks, arena, rows, np.arange(len(lights)), randoms, record=True)


# ---------------------------------------------------------------------------- the field
def test_field_is_black_with_bands_rising_to_yellow_and_white():
    w = World()
    f = w.raster((430.0, 150.0))
    assert f.shape == (480, 640) and f.dtype == np.uint8
    assert set(np.unique(f).tolist()) == {0, 1, 4, 6, 12, 14, 15}
    assert PATH_CODE not in f
    assert f[150, 430] == 15 and f[0, 0] == 0 and f[479, 639] == 0
    # Along a ray out of the light the codes never rise; the core is white, then yellow.
    ray = f[150, 430:640]
    assert np.all(np.diff(ray.astype(int)) <= 0)
    assert ray[0] == 15 and 14 in ray and ray[-1] == 0
    # Everything black lies outside the light's radius.
    yy, xx = np.nonzero(f)
    assert np.hypot(xx + 0.5 - 430, yy + 0.5 - 150).max() <= w.radius
    # Configurable size.
    assert World(width=100, height=50, radius=10).raster((50, 25)).shape == (50, 100)


def test_fitness_sums_distinct_pixels_only():
    fields = np.zeros((1, 4, 5), dtype=np.uint8)
    fields[0] = np.arange(20).reshape(4, 5) % 16
    flat = fields[0].ravel()
    pixels = np.array([[3, 3, 4, 3, 4, 7, 3], [0, 1, 2, 1, 0, 19, 19]])
    fit = path_fitness(fields, np.zeros(2, dtype=np.int64), pixels)
    assert fit.tolist() == [flat[[3, 4, 7]].sum(), flat[[0, 1, 2, 19]].sum()]
    rng = np.random.default_rng(1)
    pixels = rng.integers(0, 20, size=(30, 50))
    fit = path_fitness(fields, np.zeros(30, dtype=np.int64), pixels)
    assert fit.tolist() == [float(sum(flat[sorted(set(row))])) for row in pixels.tolist()]


def test_own_path_is_ignored_circling_twice_scores_once():
    # The light under the robot, so the circle lies wholly in the light. (Start at a pixel
    # centre: from a pixel corner, rounding sends the second lap through a few new pixels.)
    start = (320.5, 240.5)
    w = World(start=start)
    once, lap = _run("B02", [start], world=w)
    twice, laps = _run("B02B02", [start], world=w)
    thrice, _ = _run("{B02}3", [start], world=w)
    assert once[0] > 0
    assert once[0] == twice[0] == thrice[0]
    steps = lap.pixels.shape[1]
    assert set(laps.pixels[0, steps:].tolist()) <= set(lap.pixels[0].tolist())
    # Driving on covers new pixels, and they count.
    more, _ = _run("B02B01", [start], world=w)
    assert more[0] > once[0]


def test_robots_stay_inside_the_field():
    w = World()
    lights = [(430.0, 150.0)] * 40
    # Long random scout-rom programs, plus a straight run into the top wall.
    rng = np.random.default_rng(7)
    rows = rng.integers(0, len(SCOUT_ROM), size=(40, 30))
    arena = Arena(w, tuple(lights[:1]))
    _, roll = run_strings(SCOUT_ROM, arena, rows, np.zeros(40, dtype=np.int64),
                          rng.random((40, 30)), record=True)
    assert roll.xy is not None
    assert roll.xy[..., 0].min() >= 0 and roll.xy[..., 0].max() < w.width
    assert roll.xy[..., 1].min() >= 0 and roll.xy[..., 1].max() < w.height
    assert roll.pixels.min() >= 0 and roll.pixels.max() < w.width * w.height
    _, wall = _run("{B01}5", [(430.0, 150.0)])
    assert wall.xy is not None
    # 400 px of driving from y = 240 facing up: it stops against the top edge and stays.
    assert wall.xy[0, -1, 1] == pytest.approx(0.0, abs=1e-3)
    assert wall.xy[0, -1, 0] == pytest.approx(START[0], abs=1e-3)
    assert np.all(np.diff(wall.xy[0, :, 1]) <= 1e-6)


# ---------------------------------------------------------------------------- blocks
def _bearing(light):
    return np.arctan2(START[1] - light[1], light[0] - START[0])


@pytest.mark.parametrize("light", [(430, 150), (200, 170), (395, 360), (215, 330), (40, 40)])
def test_search_blocks_turn_to_the_brightest_or_darkest_direction(light):
    for text, offset in (("B05", 0.0), ("B06", np.pi)):
        _, roll = _run(text, [light])
        assert roll.headings is not None and roll.xy is not None
        err = (roll.headings[0, -1] - _bearing(light) - offset + np.pi) % (2 * np.pi) - np.pi
        assert abs(np.rad2deg(err)) < 5.0, (text, light)
        # Searching is done on the spot.
        assert np.abs(roll.xy[0, -1] - roll.xy[0, 0]).max() < 1e-3


def test_open_loop_blocks_ignore_the_light():
    for text in ("B01B03B04B02B07", "B01{B03B02}3"):
        _, a = _run(text, [(430, 150), (200, 170)])
        assert a.xy is not None
        np.testing.assert_array_equal(a.xy[0], a.xy[1])


def test_example_trio_seeks_drives_and_stops_in_the_light():
    lights = [(430, 150), (200, 170), (395, 360), (215, 330)]
    _, roll = _run("{B1{B3B2}3}2", lights, EXAMPLE)
    assert roll.xy is not None
    end = roll.xy[:, -1]
    dist = np.hypot(*(end - np.asarray(lights, dtype=np.float64)).T)
    assert np.all(dist <= World().radius)
    # It stopped: the last second of the program did not move it.
    assert np.abs(roll.xy[:, -40:] - end[:, None]).max() < 1e-4


def _doc_block_rows():
    """The rows of the block table in docs/light-seeker.md: (set, block, time, fwd/side/path,
    net turn) as written."""
    rows = []
    for line in (ROOT / "docs" / "light-seeker.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0] in ("light-ga", "scout-rom", "example"):
            rows.append((cells[0], cells[1], cells[4], cells[5], cells[6]))
    return rows


def test_docs_block_table_matches_the_simulator():
    """Every block of every set has a row, and its duration, net displacement, path length
    and net turn are what the simulator does (within a pixel / a degree)."""
    from evobots.controllers.blocks import BLOCK_SETS

    rows = _doc_block_rows()
    assert sorted((r[0], r[1]) for r in rows) == sorted(
        (bs.name, f"B{b.number}" if bs.name == "example" else b.code)
        for bs in BLOCK_SETS.values() for b in bs.blocks)
    far = [(600.0, 20.0)]  # ahead right, far outside the start
    for set_name, code, time_s, moves, turn in rows:
        bs = BLOCK_SETS[set_name]
        b = bs.block(int(code[1:]))
        assert time_s == f"{b.seconds:g} s", (set_name, code)
        _, roll = _run(code, far, bs, randoms=np.full((1, 1), 0.9))
        assert roll.xy is not None and roll.headings is not None
        d = roll.xy[0, -1] - roll.xy[0, 0]
        fwd, side = -d[1], -d[0]  # facing up: forward is -y, left is -x
        path = np.hypot(*np.diff(roll.xy[0], axis=0).T).sum()
        nums = [float(v.replace("−", "-")) for v in moves.split(" / ")] \
            if moves.count(" / ") == 2 and "-" not in moves.replace(" / ", "") else None
        if nums is not None:
            np.testing.assert_allclose([fwd, side, path], nums, atol=1.0,
                                       err_msg=f"{set_name} {code}")
        elif "(path " in moves:
            assert path == pytest.approx(float(moves.split("(path ")[1].rstrip(")")), abs=1)
        dturn = np.rad2deg(roll.headings[0, -1] - roll.headings[0, 0])
        if turn.endswith("°"):
            assert dturn == pytest.approx(float(turn[:-1].replace("−", "-")), abs=1.0), code
        elif turn == "to the light":
            bearing = np.rad2deg(_bearing(far[0]) - np.pi / 2)
            assert (dturn - bearing + 180) % 360 - 180 == pytest.approx(0, abs=6), code


def test_random_blocks_follow_their_random_numbers():
    light = [(430, 150)]
    r1 = np.full((1, 3), 0.1)
    r2 = np.full((1, 3), 0.9)
    _, a = _run("B08B01B09", light, SCOUT_ROM, randoms=r1)
    _, b = _run("B08B01B09", light, SCOUT_ROM, randoms=r1)
    _, c = _run("B08B01B09", light, SCOUT_ROM, randoms=r2)
    assert a.xy is not None and b.xy is not None and c.xy is not None
    np.testing.assert_array_equal(a.xy, b.xy)
    assert np.abs(a.xy[0, -1] - c.xy[0, -1]).max() > 10


# ---------------------------------------------------------------------------- the task
@pytest.mark.parametrize("sets", [
    ("light.mode=fixed",),
    ("light.mode=cycle",),
    ("light.mode=all",),
    ("light.mode=cycle", "controller.blocks=scout-rom", "controller.length=5",
     "controller.min_length=2"),
])
def test_population_at_once_equals_one_at_a_time(sets):
    task = _task(*sets)
    rng = np.random.default_rng(3)
    genomes = task.space.sample(rng, 16)
    for gen in (0, 1, 2):
        keys = eval_keys(11, gen, len(genomes))
        batch = task.evaluate(genomes, keys)
        single = [task.evaluate(genomes[i : i + 1], keys[i : i + 1]) for i in range(16)]
        np.testing.assert_array_equal(batch.fitness,
                                      np.concatenate([s.fitness for s in single]))
        assert batch.info is not None
        assert [d["behaviour"] for d in batch.info] == [task.behaviour(g) for g in genomes]


def test_light_modes():
    genomes = _task().space.sample(np.random.default_rng(5), 10)
    per_light = []
    for i in range(3):
        t = _task("light.mode=fixed", f"light.positions=[{list(_task().arena.positions[i])}]")
        per_light.append(t.evaluate(genomes, eval_keys(0, 0, 10)).fitness)
    per_light_a = np.stack(per_light, axis=1)

    fixed = _task("light.mode=fixed")
    assert not fixed.dynamic
    for gen in (0, 1, 2, 5):
        f = fixed.evaluate(genomes, eval_keys(0, gen, 10)).fitness
        np.testing.assert_array_equal(f, per_light_a[:, 0])

    cycle = _task("light.mode=cycle")
    assert cycle.dynamic  # survivors are re-scored when the light moves
    for gen in range(6):
        f = cycle.evaluate(genomes, eval_keys(0, gen, 10)).fitness
        np.testing.assert_array_equal(f, per_light_a[:, gen % 3])
    assert cycle.panels() == [0, 1, 2] and fixed.panels() == [0]

    every = _task("light.mode=all")
    assert not every.dynamic
    res = every.evaluate(genomes, eval_keys(0, 4, 10))
    np.testing.assert_allclose(res.fitness, per_light_a.mean(axis=1))
    assert res.info is not None
    np.testing.assert_array_equal(np.array([d["fitness_per_light"] for d in res.info]),
                                  per_light_a)


def test_decode_and_config_errors():
    task = _task()
    d = task.decode(np.array([4, 6, 3, 2, 5, 3]))
    assert d["behaviour"] == "B05B07B04B03B06B04"
    assert d["blocks"][0] == "Search light spot" and d["light_mode"] == "cycle"
    from evobots.errors import UserError

    with pytest.raises(UserError, match=r"light.positions\[1\] = \[700, 10\]: outside"):
        _task("light.positions=[[10, 10], [700, 10]]")
    with pytest.raises(UserError, match="colour 10 is the robot's own path"):
        _task("light.bands=[1, 10, 15]")
    with pytest.raises(UserError, match="controller.min_length = 7"):
        _task("controller.min_length=7")


# ---------------------------------------------------------------------------- LASM
# Seed 000's generated program, verbatim (its include path is the author's own disk).
SEED_LASM = r"""// Automatically generated program for the Lego Scout pBrick
// by a Genetic Algorithm search: B03B06B03B04
// Copyright Bert van Dam - December 13, 1999

#include "c:\lego\scout\scouttools\ScoutDef.h"

#define Arg1 10
#define Arg2 11


task 0

  // Play system sound at start of program
  plays 3

  // Turn left (B03)
  setv Arg1,2,4
  setv Arg2,2,200
  calls 4

  // Seek bright light (B05)
  setv Arg1,2,1
  setv Arg2,2,200
  calls 9

  // Turn left (B03)
  setv Arg1,2,4
  setv Arg2,2,200
  calls 4

  // Turn right (B04)
  setv Arg1,2,3
  setv Arg2,2,200
  calls 4

endt
"""


def _skeleton(text: str) -> list[str]:
    """Line structure: comments' text, numbers and the include path masked."""
    out = []
    for line in text.splitlines():
        line = re.sub(r"//.*", "// ...", line)
        line = re.sub(r'#include ".*"', '#include "..."', line)
        out.append(re.sub(r"\d+", "N", line))
    return out


def test_lasm_has_the_seeds_structure_line_for_line():
    genes = [2, 4, 2, 3]  # B03B05B03B04, the string of the seed's example
    ours = lasm_program(LIGHT_GA, genes, note="evobots light-seeker: seed 0")
    assert _skeleton(ours) == _skeleton(SEED_LASM)
    assert '#include "ScoutDef.h"' in ours.splitlines()
    # The numbers the seed shows: Arg2 200, `calls 9` with Arg1 1 for the light search (B05),
    # `calls 4` with Arg1 3 / 4 for the turns. (The seed's comments call its Arg1 4 "Turn
    # left (B03)", its list calls B03 "Turn right"; we keep its Arg1 per direction.)
    seed_calls = re.findall(r"// (.*) \((B\d\d)\)\n  setv Arg1,2,(\d+)\n  setv Arg2,2,(\d+)\n"
                            r"  calls (\d+)", SEED_LASM)
    our_calls = re.findall(r"// (.*) \((B\d\d)\)\n  setv Arg1,2,(\d+)\n  setv Arg2,2,(\d+)\n"
                           r"  calls (\d+)", ours)
    assert [c[1] for c in our_calls] == [c[1] for c in seed_calls] == ["B03", "B05", "B03",
                                                                      "B04"]
    by_direction = {name.split()[-1].lower(): (a1, a2, sub)
                    for name, _, a1, a2, sub in seed_calls if name.startswith("Turn")}
    for name, code, a1, a2, sub in our_calls:
        if name.startswith("Turn"):
            assert (a1, a2, sub) == by_direction[name.split()[-1].lower()], code
        else:
            assert (a1, a2, sub) == ("1", "200", "9") == seed_calls[1][2:]


def test_lasm_program_has_the_seeds_format():
    genes = [2, 4, 2, 3]  # the seed's example string B03B05B03B04
    text = lasm_program(LIGHT_GA, genes, note="test")
    lines = text.splitlines()
    assert lines[0] == "// Automatically generated program for the Lego Scout pBrick"
    assert lines[1] == "// by a Genetic Algorithm search: B03B05B03B04"
    for needed in ('#include "ScoutDef.h"', "#define Arg1 10", "#define Arg2 11", "task 0",
                   "  plays 3"):
        assert needed in lines
    assert lines.index("task 0") < lines.index("  plays 3")
    assert lines[-1] == "endt"
    body = [ln.strip() for ln in lines[lines.index("  plays 3") + 1 : -1] if ln.strip()]
    assert len(body) == 4 * len(genes)
    for i, g in enumerate(genes):
        b = LIGHT_GA.blocks[g]
        comment, a1, a2, call = body[4 * i : 4 * i + 4]
        assert comment == f"// {b.name} ({b.code})"
        assert a1 == f"setv Arg1,2,{b.scout.arg1}"
        assert a2 == "setv Arg2,2,200"
        assert call == f"calls {b.scout.sub}"
    # The numbers the seed's program shows: turns are `calls 4` with Arg1 3 / 4, seeking the
    # light is `calls 9` with Arg1 1.
    assert "setv Arg1,2,3\n  setv Arg2,2,200\n  calls 4" in text
    assert "setv Arg1,2,4\n  setv Arg2,2,200\n  calls 4" in text
    assert "// Search light spot (B05)\n  setv Arg1,2,1\n  setv Arg2,2,200\n  calls 9" in text


def test_outputs_path_png_and_gif(tmp_path):
    """The outputs with ``output.gif``: path.png, best.lasm and an animation whose path
    grows frame by frame and ends where the simulated robot ends, in every panel."""
    task = _task("output.gif=true")
    genome = _genes("B05B01B01B02B01B03")
    champ = Champion(genome, 0.0, 0, 0, np.zeros(3, dtype=np.int64))
    outs = render(task.write_outputs(tmp_path, champ), tmp_path)
    assert {o.name for o in outs} == {"path.png", "best.lasm", "path.gif"}
    import imageio.v3 as iio

    frames = iio.imread(tmp_path / "path.gif", index=None)
    w, h = task.world.width // 2, task.world.height // 2
    assert frames.shape[0] > 10 and frames.shape[1:] == (h, 3 * w + 2 * 2, 3)
    green = (frames == EGA_RGB[PATH_CODE]).all(axis=-1)
    grown = green.sum(axis=(1, 2))
    assert grown[0] > 0 and np.all(np.diff(grown) >= 0) and grown[-1] > 5 * grown[0]
    _, roll = _run("B05B01B01B02B01B03", task.arena.positions)
    assert roll.xy is not None
    for j, (x, y) in enumerate(roll.xy[:, -1]):
        col, row = j * (w + 2) + int(x) // 2, int(y) // 2
        assert green[-1, max(row - 1, 0) : row + 2, col - 1 : col + 2].any(), j
        # Each panel has its own light (white core), not yet driven over in frame 0.
        lx, ly = task.arena.positions[j]
        assert (frames[0, int(ly) // 2, j * (w + 2) + int(lx) // 2] == 255).all()
    # Off by default.
    outs = render(_task().write_outputs(tmp_path / "b", champ), tmp_path / "b")
    assert "path.gif" not in {o.name for o in outs}


# ---------------------------------------------------------------------------- science
SCIENCE_SEEDS = range(10)
SCIENCE_SETS = ["ga.population=50", "ga.generations=20"]


def _evolve_lockstep(mode: str, seeds, sets, root: Path) -> list[RunLoop]:
    """One real ``RunLoop`` per seed (GA, task and champion choice of ``evobots run``), their
    populations scored in one batch per generation instead of one ``RunLoop.run`` each.

    The task is a pure function of (genome, key), so each runner gets exactly the history
    that ``evobots run`` would (checked in test_lockstep_equals_real_runs). Nothing is
    written under ``root``: only ``RunLoop.run`` writes."""
    runners = []
    for s in seeds:
        cfg, _ = build_config("light-seeker", [*sets, f"light.mode={mode}"], s)
        runners.append(RunLoop(cfg, root / f"{mode}-{s}", preset="light-seeker"))
    task = runners[0].environment
    while live := [r for r in runners if not r.optimizer.done]:
        step_together([r.experiment for r in live], task.evaluate)
    return runners


def test_lockstep_equals_real_runs(tmp_path):
    sets = ["ga.population=20", "ga.generations=4"]
    lock = _evolve_lockstep("cycle", [3, 4], sets, tmp_path / "lock")
    for r in lock:
        seed = r.config.seed
        cfg, _ = build_config("light-seeker", [*sets, "light.mode=cycle"], seed)
        real = RunLoop.create(cfg, tmp_path / f"real-{seed}", preset="light-seeker")
        real.run()
        np.testing.assert_array_equal(r.optimizer.population, real.optimizer.population)
        np.testing.assert_array_equal(r.optimizer.fitness, real.optimizer.fitness)
        best = json.loads((tmp_path / f"real-{seed}" / "best.json").read_text())
        champ = r.champion()
        assert best["genome"] == champ.genome.tolist()
        assert best["fitness"] == champ.fitness
    assert not (tmp_path / "lock").exists()


def _b05_rate_and_unseen(runners: list[RunLoop]) -> tuple[float, float, list[str]]:
    """Share of the runs' champions (``RunLoop.champion``, as ``evobots run`` picks them)
    that contain B05, and their mean fitness with the light at an unseen position."""
    champs = [r.champion() for r in runners]
    genomes = np.stack([c.genome for c in champs])
    search_light = LIGHT_GA.number_of("Search light spot") - 1
    rate = float((genomes == search_light).any(axis=1).mean())
    task = runners[0].environment
    arena = Arena(task.world, (UNSEEN_POSITION,))
    fit, _ = run_strings(task.blocks, arena, genomes, np.zeros(len(genomes), dtype=np.int64))
    return rate, float(fit.mean()), [task.behaviour(g) for g in genomes]


@pytest.mark.slow
def test_moving_light_breeds_search_light_and_generalises(tmp_path):
    """Seed 000's over-adaptation result, over 10 seeds per mode."""
    rates, unseen = {}, {}
    for mode in ("fixed", "cycle"):
        runners = _evolve_lockstep(mode, SCIENCE_SEEDS, SCIENCE_SETS, tmp_path)
        # The real champion choice: best ever for the fixed light, best of the final
        # population for the moving one (dynamic task).
        assert runners[0].environment.dynamic == (mode == "cycle")
        rates[mode], unseen[mode], strings = _b05_rate_and_unseen(runners)
        print(mode, strings)
    print(f"B05 rate {rates}, fitness with the light at unseen {UNSEEN_POSITION}: {unseen}")
    assert rates["cycle"] > rates["fixed"]
    assert unseen["cycle"] > unseen["fixed"]


# ---------------------------------------------------------------------------- CLI
def test_cli_run_writes_the_outputs(run_cli, tmp_path):
    out = tmp_path / "ls"
    r = run_cli("run", "light-seeker", "--seed", "5", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("fitness.png", "path.png", "best.lasm", "best.json"):
        assert (out / name).stat().st_size > 0, name
    best = json.loads((out / "best.json").read_text())
    string = best["phenotype"]["behaviour"]
    assert parse_behaviour(string, LIGHT_GA) and len(expand(parse_behaviour(string))) == 6
    lasm = (out / "best.lasm").read_text()
    for needed in ("task 0", "plays 3", "calls", "endt", string):
        assert needed in lasm
    assert lasm.count("calls ") == 6

    # The light moves, so the champion is the best of the final population (which survived
    # the moves), not the luckiest single score: its fitness is the last generation's max.
    hist = read_history(out / "history.csv")
    fit = np.fromfile(out / "fitness.f64", dtype="<f8")
    pop = int(tomllib.loads((out / "config.toml").read_text())["optimizer"]["population"])
    assert fit.size == pop * len(hist)
    assert best["fitness"] == fit[-pop:].max() == float(hist[-1]["best"])
    assert best["generation"] == len(hist) - 1

    r = run_cli("export", str(out), "--format", "lasm", "--out", str(tmp_path / "x.lasm"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "x.lasm").read_text() == lasm
    r = run_cli("export", str(out), "--format", "mjcf")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "exports lasm" in r.stderr


def test_cli_behaviour_expand_and_png(run_cli, tmp_path):
    r = run_cli("behaviour", "{B1{B3B2}3}2", "--blocks", "scout-rom", "--expand")
    assert r.returncode == 0, r.stderr
    assert "B01B03B02B03B02B03B02B01B03B02B03B02B03B02" in r.stdout
    assert "14 blocks" in r.stdout

    png = tmp_path / "p.png"
    r = run_cli("behaviour", "B05B07B04B03B06B04", "--png", str(png))
    assert r.returncode == 0, r.stderr
    assert "fitness:" in r.stdout and png.stat().st_size > 0
    # The seed's "universal" string finds the light wherever it is.
    for line in [ln for ln in r.stdout.splitlines() if ln.startswith("light at")]:
        assert float(line.rsplit(" ", 1)[1]) > 0, line

    r = run_cli("behaviour", "B5B1B1B2", "--light", "100,100", "600,400")
    assert r.returncode == 0, r.stderr
    assert "light at (100, 100)" in r.stdout and "light at (600, 400)" in r.stdout


@pytest.mark.parametrize(("args", "message"), [
    (["{B1{B3B2}3"], "unclosed '{' at column 1: expected '}' at column 11"),
    (["B1B2B3}"], "unexpected '}' at column 7"),
    (["B1B9"], "no block B09 in light-ga (B01-B07) at column 3"),
    (["B1", "--light", "3,x"], "--light 3,x: expected X,Y"),
    (["B1", "--light", "700,10"], "--light 700,10: outside the 640x480 field"),
    (["B1", "--light", "nan,10"], "--light nan,10: expected finite X,Y"),
    (["B1", "--light"], "argument --light: expected at least one argument"),
    (["B1", "--blocks", "nope"], "argument --blocks: invalid choice: 'nope'"),
    (["B1", "--seed", "-1"], "argument --seed: -1: must be >= 0"),
    (["B1", "--png", "p.xyz"], "--png p.xyz: cannot write '.xyz' pictures"),
    (["B1", "--png", "p"], "--png p: no file suffix"),
    ([], "the following arguments are required: STRING"),
    (["{B1}1000"], "repeat count 1000 must be in 1..999 at column 5"),
    (["B1" * 1001], "at most 1000 are allowed (column 2001)"),
    (["B1\x1b"], "unexpected '\\x1b' at column 3"),
])
def test_cli_behaviour_errors_are_one_line_status_2(run_cli, args, message):
    r = run_cli("behaviour", *args)
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_cli_bad_light_mode_is_one_line(run_cli):
    r = run_cli("run", "light-seeker", "--set", "light.mode=sometimes", "--out", "runs/never")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "light.mode" in r.stderr


# ---------------------------------------------------------------------------- benchmark
def test_benchmark_quick_json():
    script = ROOT / "benchmarks" / "light_seeker.py"
    r = subprocess.run([sys.executable, str(script), "--quick", "--json"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["default_run_s"] > 0 and doc["evals_per_s"] > 0
