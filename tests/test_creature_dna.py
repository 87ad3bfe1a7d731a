"""Seed 001's creature DNA: the genome space and its operators, decoding into body plans in
both modes, the wave motors and the framework's DNA CSV files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evobots.algorithms import GA, GASettings
from evobots.controllers.creature_motors import WaveMotors
from evobots.errors import UserError
from evobots.genomes.creature import GENE_INDEX, GENE_LENGTH, TOP, CreatureSpace
from evobots.robots.creature import (
    COMPAT_MIN_MASS,
    MIN_LENGTH,
    MIN_MASS,
    MIN_RADIUS,
    CreatureError,
    creature_plan,
    decode_dna,
    expand_links,
    expanded_count,
    rpy_quat,
)
from evobots.sim.dna_csv import format_dna_csv, parse_dna_csv, read_dna_csv, write_dna_csv
from evobots.sim.plan import BodyPlan, quat_to_mat

I = GENE_INDEX  # noqa: E741 - a short name for the gene columns


def gene(**values: float) -> np.ndarray:
    """A gene of mid values (0.5, link sizes 0.2 m) with some values set by name."""
    g = np.full(GENE_LENGTH, 0.5)
    g[I["link-length"]] = g[I["link-radius"]] = 0.2
    g[I["link-recurrence"]] = 0.0
    for k, v in values.items():
        g[I[k.replace("_", "-")]] = v
    return g


def fixed_dna() -> np.ndarray:
    # Gene 1 can only hang from the root (int(p · 1) = 0); recurrence 0.3 gives
    # int(0.3 · 4 + 1) = 2 copies. Gene 2: int(0.6 · 2) = 1, under gene 1; int(0.55 · 4 + 1) =
    # 3 copies. Gene 3: int(0.2 · 3) = 0, under the root; int(0 · 4 + 1) = 1 copy.
    # After recurrence: the root, 2 copies of gene 1 each with its own 3 copies of gene 2,
    # and 1 copy of gene 3: 1 + 2 · (1 + 3) + 1 = 10 links.
    return np.array([
        gene(),
        gene(joint_parent=0.9, link_recurrence=0.3),
        gene(joint_parent=0.6, link_recurrence=0.55),
        gene(joint_parent=0.2, link_recurrence=0.0, joint_origin_rpy_1=0.05,
             joint_origin_rpy_2=0.0, joint_origin_rpy_3=0.0),
    ])


def chain_dna(k: int, copies_gene: float = 0.99) -> np.ndarray:
    """Gene i hangs from gene i - 1 (int(p · i) = i - 1), each with 4 copies."""
    genes = [gene()]
    for i in range(1, k):
        genes.append(gene(joint_parent=(i - 0.5) / i, link_recurrence=copies_gene))
    return np.array(genes)


# --------------------------------------------------------------------------- decoding
def test_fixed_dna_expands_to_the_hand_counted_links():
    flat = decode_dna(fixed_dna())
    assert [f.parent for f in flat] == [None, 0, 1, 0]
    assert [f.copies for f in flat] == [1, 2, 3, 1]
    links, total = expand_links(flat)
    assert total == len(links) == 10 == expanded_count(flat)
    # The framework's depth-first order: each copy followed by its own subtree.
    assert [e.gene for e in links] == [0, 1, 2, 2, 2, 1, 2, 2, 2, 3]
    # Sibling indices count every child (gene and copy) of one expanded parent from 2.
    assert [e.sibling for e in links] == [1, 2, 2, 3, 4, 3, 2, 3, 4, 4]
    assert [e.parent for e in links] == [None, 0, 1, 1, 1, 0, 5, 5, 5, 0]
    assert len({e.name for e in links}) == 10
    plan, motors, notes = creature_plan(fixed_dna())
    assert len(plan.links) == 10 and len(plan.hinges) == 9 == motors.n and notes == []


def test_the_sibling_index_multiplies_the_roll():
    plan, _, _ = creature_plan(fixed_dna())
    last = plan.links[-1]  # gene 3, the root's fourth child: sibling index 4
    roll = 0.05 * 2 * math.pi * 4
    c, s = math.cos(roll), math.sin(roll)
    assert quat_to_mat(last.quat) == pytest.approx(np.array([[1, 0, 0], [0, c, -s], [0, s, c]]))
    assert last.pos == pytest.approx((0.5, 0.5, 0.5))  # xyz genes, not scaled by the index


def test_rpy_quat_is_urdf_fixed_axis_rpy():
    rng = np.random.default_rng(4)
    angles = rng.uniform(-4, 4, size=(20, 3))
    for (r, p, y), q in zip(angles, rpy_quat(angles), strict=True):
        rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
        ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
        rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
        assert quat_to_mat(q) == pytest.approx(rz @ ry @ rx)


def test_compat_plan_is_the_framework_body():
    dna = np.array([gene(link_shape=0.9, link_mass=0.9),
                    gene(joint_axis_xyz=0.33, link_shape=0.5, joint_type=0.1),
                    gene(joint_axis_xyz=0.34, joint_parent=0.0, link_length=0.4),
                    gene(joint_axis_xyz=0.67, joint_parent=0.9, link_radius=0.1)])
    plan, motors, notes = creature_plan(dna, "compat")
    assert notes == []
    for lk in plan.links:
        (g,) = lk.geoms
        assert g.kind == "cylinder"  # the shape gene is ignored
        r, half = g.size
        assert lk.mass == pytest.approx(math.pi * r * r * 2 * half)  # the mass gene too
    assert plan.links[2].geoms[0].size == pytest.approx((0.2, 0.2))
    assert [j.axis for j in plan.joints] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    for j in plan.joints:
        assert j.kind == "hinge" and not j.limited  # joint-type 0.1 still revolute
    assert len(plan.actuators) == 3 == motors.n
    for a in plan.actuators:
        assert (a.mode, a.torque_limit, a.speed_limit) == ("velocity", 5.0, 1.0)
    assert motors.gain.tolist() == [1.0, 1.0, 1.0]  # the framework never uses control-amp


def test_default_plan_fixes_the_physics():
    dna = np.array([gene(link_shape=0.9, link_mass=1.0),
                    gene(link_shape=0.1, joint_type=0.7, link_mass=0.0),
                    gene(link_shape=0.5, joint_type=0.3, joint_parent=0.0),
                    gene(link_shape=0.9, joint_type=0.9, control_amp=0.4, joint_parent=0.9)])
    plan, motors, notes = creature_plan(dna, "default")
    kinds = [lk.geoms[0].kind for lk in plan.links]
    assert kinds == ["box", "cylinder", "sphere", "box"]
    assert [j.kind for j in plan.joints] == ["hinge", "fixed", "hinge"]
    for j in plan.hinges:
        assert j.limited and (j.lower, j.upper) == pytest.approx((-math.pi / 2, math.pi / 2))
    assert [a.mode for a in plan.actuators] == ["position"] * 2 == ["position"] * motors.n
    # Mass: 0.1..2 kg from the gene (1.0 is clipped to 0.9999 first), times the volume
    # over 0.1 m³ within [0.25, 4]: the 0.4 x 0.4 x 0.2 m box is 0.032 m³.
    assert plan.links[0].mass == pytest.approx((0.1 + 1.9 * TOP) * 0.32)
    assert plan.links[1].mass == pytest.approx(0.1 * plan.links[1].geoms[0].volume / 0.1)
    small, _, _ = creature_plan(np.array([gene(link_radius=0.05, link_mass=0.5)]), "default")
    assert small.root.mass == pytest.approx((0.1 + 1.9 * 0.5) * 0.25)  # the factor's floor
    compat, _, _ = creature_plan(dna, "compat")
    assert plan.links[0].mass != compat.links[0].mass
    # Inertia from the geometry (the framework writes 0.03 on every axis).
    box = plan.links[0]
    _, inertia = box.mass_properties()
    assert np.diag(inertia) == pytest.approx(np.diag(box.geoms[0].inertia(box.mass)))
    assert motors.gain == pytest.approx([0.5, 0.4])  # control-amp gene: fraction of the range


def test_link_cap_keeps_the_first_64_breadth_first():
    dna = chain_dna(5)  # 1 + 4 + 16 + 64 + 256 = 341 links after recurrence
    plan, motors, notes = creature_plan(dna, max_links=64)
    assert len(plan.links) == 64 and motors.n == 63
    assert any("341 links" in n and "64" in n for n in notes)
    links, total = expand_links(decode_dna(dna), 64)
    depths = np.bincount([e.depth for e in links])
    assert total == 341 and depths.tolist() == [1, 4, 16, 43]
    # A 16-gene chain would have (4^16 - 1) / 3 links: counted exactly, never built.
    big = chain_dna(16)
    assert expanded_count(decode_dna(big)) == (4**16 - 1) // 3
    plan, _, notes = creature_plan(big)
    assert len(plan.links) == 64 and str((4**16 - 1) // 3) in notes[-1]


def test_nan_and_out_of_range_values_are_repaired_or_rejected():
    dna = fixed_dna()
    dna[1, I["joint-parent"]] = np.nan
    dna[2, I["link-length"]] = 1.7
    dna[3, I["link-radius"]] = -0.2
    plan, _, notes = creature_plan(dna)
    text = " ".join(notes)
    assert "NaN" in text and "gene 1 joint-parent" in text
    assert "gene 2 link-length" in text and "gene 3 link-radius" in text
    assert any("radius raised" in n for n in notes)
    assert plan.links[2].geoms[0].size[1] == pytest.approx(TOP / 2)
    with pytest.raises(CreatureError) as err:
        creature_plan(dna, repair="reject")
    assert any("NaN" in r and "rejected" in r for r in err.value.reasons)
    with pytest.raises(CreatureError, match="no genes"):
        creature_plan(np.zeros((0, GENE_LENGTH)))
    with pytest.raises(CreatureError, match="17"):
        creature_plan(np.zeros((2, 16)))


def test_tiny_links_get_minimum_sizes_and_mass():
    # Compat keeps the framework's sizes; only exact zeros are raised (to what MuJoCo takes).
    dna = np.array([gene(link_length=0.0, link_radius=0.0)])
    plan, motors, notes = creature_plan(dna)
    (g,) = plan.root.geoms
    assert min(g.size) > 0 and plan.root.mass == COMPAT_MIN_MASS and motors.n == 0
    assert len(notes) == 3
    # Default mode raises small links to its minimum sizes and mass.
    dna = np.array([gene(link_length=0.001, link_radius=0.001, link_shape=0.1)])
    plan, _, notes = creature_plan(dna, "default")
    assert plan.root.geoms[0].size == (MIN_RADIUS, MIN_LENGTH / 2)
    assert plan.root.mass >= MIN_MASS and len(notes) == 2


@pytest.mark.parametrize("mode", ["compat", "default"])
def test_200_random_dnas_make_valid_plans(mode):
    space = CreatureSpace(max_genes=10, start_genes=10)
    pop = space.sample(np.random.default_rng(11), 200)
    for i, row in enumerate(pop):
        plan, motors, _ = creature_plan(row, mode)  # a flat genome row decodes directly
        assert isinstance(plan, BodyPlan) and 1 <= len(plan.links) <= 64
        assert motors.n == len(plan.actuators) == len(plan.hinges)
        if i < 5:
            assert BodyPlan.from_json(plan.to_json()).to_json() == plan.to_json()


# --------------------------------------------------------------------------- genome space
def test_sample_counts_and_padding():
    space = CreatureSpace(max_genes=8, min_genes=2, start_genes=5)
    pop = space.sample(np.random.default_rng(0), 300)
    counts = space.gene_counts(pop)
    assert pop.shape == (300, 8 * 17) and pop.dtype == np.float64
    assert counts.min() == 2 and counts.max() == 5
    assert np.isnan(pop).sum() == (8 - counts).sum() * 17
    assert ((pop[~np.isnan(pop)] >= 0) & (pop[~np.isnan(pop)] < 1)).all()
    framework = CreatureSpace(start_genes=3, start_min_genes=3)
    assert (framework.gene_counts(framework.sample(np.random.default_rng(0), 20)) == 3).all()
    row = pop[0]
    assert np.array_equal(space.from_json(space.to_json(row)), row, equal_nan=True)
    assert len(space.to_json(row)) == counts[0]


def test_crossover_rate_0_copies_and_rate_1_splices():
    space = CreatureSpace(max_genes=8, start_genes=8)
    rng = np.random.default_rng(2)
    a, b = space.sample(rng, 50), space.sample(rng, 50)
    c1, c2 = space.crossover(rng, a, b, "two_point", 0.0)
    assert np.array_equal(c1, a, equal_nan=True) and np.array_equal(c2, b, equal_nan=True)
    c1, c2 = space.crossover(rng, a, b, "two_point", 1.0)
    changed = 0
    for i in range(50):
        ga, gb, child = space.genes(a[i]), space.genes(b[i]), space.genes(c1[i])
        assert np.array_equal(child[0], ga[0])  # a[:i] keeps a's root gene
        # child = a[:cut] + b[j:]: find the cut where the rest is a tail of b.
        ok = False
        for cut in range(1, len(ga) + 1):
            if not np.array_equal(child[:cut], ga[:cut]):
                break
            rest = child[cut:]
            for j in range(len(gb)):
                tail = gb[j:][: space.max_genes - cut]
                if len(rest) == len(tail) and np.array_equal(rest, tail):
                    ok = True
        assert ok and 2 <= len(child) <= 8
        changed += not np.array_equal(c1[i], a[i], equal_nan=True)
    assert changed > 30
    frame = CreatureSpace(max_genes=8, start_genes=8, crossover_style="framework")
    f1, _ = frame.crossover(rng, a, b, "one_point", 1.0)
    assert (frame.gene_counts(f1) <= frame.gene_counts(a)).all()  # cut back to len(a)


def test_shrink_and_grow_stay_within_bounds():
    space = CreatureSpace(max_genes=6, min_genes=2, start_genes=6)
    rng = np.random.default_rng(3)
    pop = space.sample(rng, 100)
    counts = space.gene_counts(pop)
    shrunk = space.shrink(rng, pop, 1.0)
    assert (space.gene_counts(shrunk) == np.maximum(counts - 1, 2)).all()
    # The remaining genes are the old ones in order, one left out.
    g_old, g_new = space.genes(pop[0]), space.genes(shrunk[0])
    assert any(np.array_equal(np.delete(g_old, k, axis=0), g_new) for k in range(len(g_old)))
    grown = space.grow(rng, shrunk, 1.0)
    assert (space.gene_counts(grown) == np.minimum(space.gene_counts(shrunk) + 1, 6)).all()
    assert np.array_equal(space.genes(grown[0])[:-1], g_new)
    for _ in range(50):
        pop = space.vary(rng, pop, 0.5, 0.5)
        c = space.gene_counts(pop)
        assert c.min() >= 2 and c.max() <= 6
        assert np.isnan(pop).sum() == (6 - c).sum() * 17  # padding stays whole genes
    assert np.array_equal(space.shrink(rng, pop, 0.0), pop, equal_nan=True)
    assert np.array_equal(space.grow(rng, pop, 0.0), pop, equal_nan=True)


def test_point_mutation_modes():
    rng = np.random.default_rng(5)
    frame = CreatureSpace(max_genes=4, start_genes=2, point_mode="framework")
    pop = frame.sample(rng, 20)
    mask = ~np.isnan(pop)
    out = frame.mutate(rng, pop, np.ones(pop.shape, dtype=bool))
    assert out[mask] == pytest.approx(np.minimum(pop[mask] + 0.1, TOP))  # only ever upward
    assert np.isnan(out[~mask]).all()
    step = CreatureSpace(max_genes=4, start_genes=2)
    out = step.mutate_rate(rng, pop, 0.5)
    v = out[mask]
    assert ((v >= 0) & (v <= TOP)).all() and (v < pop[mask]).any()
    assert (np.abs(v - pop[mask]) <= 0.1 + 1e-12).all()
    out = step.mutate_points(rng, pop, 7)
    assert (out[mask] != pop[mask]).sum() == 7


def test_diversity_is_0_for_clones_and_about_1_when_random():
    space = CreatureSpace(max_genes=5, start_genes=5, start_min_genes=5)
    pop = space.sample(np.random.default_rng(6), 400)
    assert space.diversity(pop) == pytest.approx(1.0, abs=0.05)
    assert space.diversity(np.repeat(pop[:1], 10, axis=0)) == 0.0


def test_the_ga_breeds_creatures_and_vary_applies_on_top():
    space = CreatureSpace(max_genes=6, start_genes=3)
    ga = GA(space, GASettings(population=20, generations=5, mutation_rate=0.05),
            np.random.default_rng(8))
    for _ in range(4):
        pop = ga.ask()
        ga.tell(space.gene_counts(pop).astype(float))
    kids = space.vary(ga.rng, ga.breed_children(10))
    c = space.gene_counts(kids)
    assert kids.shape == (10, 6 * 17) and c.min() >= 1 and c.max() <= 6


# --------------------------------------------------------------------------- motors
def test_wave_motors_against_hand_computed_values():
    # One pulse motor (freq 1 rad per update) and one sine (0.5 rad per update), updates
    # every 0.1 s, the first at t = 0: the output in [0.1 k, 0.1 (k + 1)) uses phase
    # (k + 1) · freq mod 2π.
    w = WaveMotors(pulse=np.array([[True, False]]), gain=np.array([[1.0, 0.5]]),
                   freq=np.array([[1.0, 0.5]]))
    times = np.array([0.0, 0.25, 0.35, 0.65, 0.7, 0.99])
    out = w.open_loop(times)
    assert out.shape == (1, 6, 2)
    # Pulse phases 1, 3, 4, 7 - 2π = 0.717, 8 - 2π = 1.717, 10 - 2π = 3.717: +1 below π.
    assert out[0, :, 0].tolist() == [1.0, 1.0, -1.0, 1.0, 1.0, -1.0]
    # Sine phases 0.5, 1.5, 2.0, 3.5, 4.0, 5.0, times the gain 0.5.
    assert out[0, :, 1] == pytest.approx(0.5 * np.sin([0.5, 1.5, 2.0, 3.5, 4.0, 5.0]))
    assert w(0.35, np.zeros((1, 0))) == pytest.approx(out[:, 2, :])
    # The framework's own loop: phase = (phase + freq) % 2π before each output.
    phase, seq = 0.0, []
    for _ in range(40):
        phase = (phase + 0.5) % (2 * math.pi)
        seq.append(math.sin(phase))
    t = np.arange(40) * 0.1
    assert w.open_loop(t)[0, :, 1] == pytest.approx(0.5 * np.array(seq))


def test_wave_motors_batch_pads_to_the_widest_creature():
    rng = np.random.default_rng(9)
    plans = [creature_plan(rng.random((k, 17)), mode) for k, mode in
             ((1, "compat"), (3, "default"), (4, "compat"))]
    motors = [m for _, m, _ in plans]
    w = WaveMotors.batch(motors)
    assert w.n == 3 and w.n_outputs == max(m.n for m in motors)
    out = w.open_loop(np.linspace(0, 5, 51))
    for i, m in enumerate(motors):
        assert (out[i, :, m.n:] == 0).all()
        assert (np.abs(out[i, :, : m.n]) <= 1.0).all()
    sub = w.take(np.array([2]))
    assert sub.n == 1 and np.array_equal(sub.open_loop(np.array([1.0]))[0], out[2, 10:11])
    assert not w.reads_sensors


# --------------------------------------------------------------------------- CSV
def test_dna_csv_round_trips_in_the_framework_format(tmp_path):
    genes = np.random.default_rng(10).random((5, 17))
    genes[0, 0], genes[1, 1] = 0.0, TOP
    path = write_dna_csv(genes, tmp_path / "elite_3.csv")
    text = path.read_text()
    assert text.count("\n") == 5 and all(line.endswith(",") for line in text.splitlines())
    back = read_dna_csv(path)
    assert back.dtype == np.float64 and np.array_equal(back, genes)  # bit for bit
    # Blank lines, spaces, CRLF and several trailing commas are accepted.
    loose = "\n\n" + format_dna_csv(genes[:2]).replace(",\n", ", ,\r\n") + "\n  \n"
    assert np.array_equal(parse_dna_csv(loose), genes[:2])


@pytest.mark.parametrize(("text", "line", "message"), [
    ("0.1," * 17 + "\n\n" + "0.2," * 16 + "\n", 3, "16 values, a gene has 17"),
    ("0.1," * 17 + "\n" + "0.1," * 5 + "abc," + "0.1," * 11 + "\n", 2,
     "value 6 (joint-type): 'abc' is not a number"),
    ("0.1," * 3 + "1.5," + "0.1," * 13 + "\n", 1, "value 4 (link-recurrence): 1.5 is outside"),
    ("0.1," * 16 + "nan,\n", 1, "value 17 (control-freq): nan is outside"),
    ("0.1,,0.1," + "0.1," * 14 + "\n", 1, "value 2 (link-length): '' is not a number"),
])
def test_dna_csv_errors_name_the_file_and_line(tmp_path, text, line, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(UserError) as err:
        read_dna_csv(path)
    assert str(err.value).startswith(f"{path}, line {line}")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_dna_csv_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("\n  \n")
    with pytest.raises(UserError, match="no genes"):
        read_dna_csv(empty)
    with pytest.raises(UserError, match="cannot read"):
        read_dna_csv(tmp_path / "missing.csv")
    with pytest.raises(ValueError):
        format_dna_csv(np.full((1, 17), np.nan))
