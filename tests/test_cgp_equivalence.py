"""CGP's fast paths give exactly what the plain computations give: the same draws, the same
phenotype comparisons, the same diversity, the same kernel outputs."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.controllers.base import ControllerIO
from evobots.controllers.cgp import CGPEncoding, CGPSettings
from evobots.genomes.base import GenomeSpace, categorical_diversity
from evobots.genomes.cgp import FUNCTION, OUTPUT, PARAM, SOURCE, CGPSpace

IO = ControllerIO(("a", "b", "c"), ("y", "z"), 0.02, fixed_inputs=True)
SHAPES = [(3, 6, 2), (1, 40, None), (5, 5, 1)]


def spaces():
    for mode in ("feed-forward", "cyclic", "recurrent"):
        for functions in ("basic", "const", "boolean", "log"):
            for rows, columns, lb in SHAPES:
                yield CGPEncoding(CGPSettings(mode=mode, functions=functions, rows=rows,
                                              columns=columns, levels_back=lb), IO).space


def reference_draw(sp: CGPSpace, rng: np.random.Generator, pos: np.ndarray,
                   current: np.ndarray | None) -> np.ndarray:
    """``CGPSpace._draw`` as first written: one formula for every mode."""
    g = sp._genes
    kind = g["kind"][pos]
    ni = sp.n_inputs
    lo, hi = g["lo"][pos], g["hi"][pos]
    recurrent = np.zeros(len(pos), dtype=bool)
    if sp.mode == "recurrent":
        recurrent = (kind == SOURCE) & (rng.random(len(pos)) < sp.recurrent_probability)
        lo = np.where(recurrent, g["rlo"][pos], lo)
        hi = np.where(recurrent, sp.n_nodes, hi)
    n_in = np.where(recurrent, 0, ni)
    size = np.where(kind == FUNCTION, sp.n_functions,
                    np.where(kind == PARAM, sp.param_levels, n_in + hi - lo))
    size = np.maximum(size, 1)
    if current is None:
        r = (rng.random(len(pos)) * size).astype(np.int64)
    else:
        cur = np.asarray(current, dtype=np.int64)
        node = cur - ni
        is_src = (kind == SOURCE) | (kind == OUTPUT)
        rank = np.where(~is_src, cur,
                        np.where(cur < n_in, cur,
                                 np.where((node >= lo) & (node < hi), n_in + node - lo, -1)))
        many = size > 1
        r = (rng.random(len(pos)) * np.where(many & (rank >= 0), size - 1, size)).astype(
            np.int64)
        r = np.where(many & (rank >= 0) & (r >= rank), r + 1, r)
    r = np.minimum(r, size - 1)
    src = (kind == SOURCE) | (kind == OUTPUT)
    return np.where(src & (r >= n_in), ni + lo + (r - n_in), r).astype(np.int64)


def test_draws_and_mutations_equal_the_plain_formulas():
    for sp in spaces():
        a, b = np.random.default_rng(4), np.random.default_rng(4)
        pop = sp.sample(a, 30)
        np.testing.assert_array_equal(pop, reference_draw(sp, b, np.tile(
            np.arange(sp.width), 30), None).reshape(30, sp.width))
        # Current values out of their ranges too (genomes this space did not make).
        cur = pop.ravel().copy()
        cur[::7] = sp.n_inputs + sp.n_nodes + 3
        pos = np.tile(np.arange(sp.width), 30)
        np.testing.assert_array_equal(sp._draw(a, pos, cur), reference_draw(sp, b, pos, cur))
        for rate, probability in ((0.05, 1.0), (0.3, 1.0), (0.05, 0.5)):
            mine = sp.mutate_rate(a, pop, rate, probability)
            plain = GenomeSpace.mutate_rate(sp, b, pop, rate, probability)
            np.testing.assert_array_equal(mine, plain)
        assert a.random() == b.random()  # the streams are still in step


def test_few_gene_draws_equal_the_plain_formulas():
    # A mutation of a few genes draws in Python, not numpy: the same values and draws.
    rng = np.random.default_rng(12)
    for sp in spaces():
        pop = sp.sample(rng, 3)
        for k in (1, 5, 32, 33, 100):
            pos = rng.integers(0, sp.width, k)
            cur = pop[rng.integers(0, 3, k), pos]
            cur[::3] = rng.integers(-2, sp.n_inputs + sp.n_nodes + 4, len(cur[::3]))
            seed = int(rng.integers(1 << 30))
            a, b = np.random.default_rng(seed), np.random.default_rng(seed)
            np.testing.assert_array_equal(sp._draw(a, pos, cur),
                                          reference_draw(sp, b, pos, cur))
            assert a.random() == b.random()


def test_a_family_equals_mutants_and_their_phenotype_check():
    rng = np.random.default_rng(13)
    for sp in spaces():
        for rate in (0.0, 0.02, 0.1, 0.3, 1.0):
            parent = sp.sample(rng, 1)[0]
            seed = int(rng.integers(1 << 30))
            a, b = np.random.default_rng(seed), np.random.default_rng(seed)
            pop, same = sp.family(a, parent, 6, rate)
            plain = sp.mutate_rate(b, np.repeat(parent[None], 6, axis=0), rate)
            np.testing.assert_array_equal(pop, np.concatenate([parent[None], plain]))
            np.testing.assert_array_equal(same, sp.same_phenotype(parent, plain))
            assert a.random() == b.random()
            # Children remembered with their parent's graph decode as they would alone.
            for kid in plain:
                entry = sp._entry(kid)
                fresh = sp.decoder.reference(kid)
                assert (entry.nodes, entry.stages) == (fresh.nodes, fresh.stages)
                nodes = np.array(fresh.nodes, dtype=np.int64)
                np.testing.assert_array_equal(sp.expressed(kid[None])[0],
                                              sp._expressed(kid, nodes))


def _plain_active_levels(sp: CGPSpace, genome: np.ndarray) -> tuple[list[bool], list[int]]:
    """The active nodes by a plain recursive walk, and levels as 1 + the deepest source
    (slot + 1 for every active node when one reads at or after itself)."""
    fn, src, _, outs = sp.split(genome[None])
    ni, nn = sp.n_inputs, sp.n_nodes
    active = [False] * nn

    def reads(k: int) -> list[int]:
        f = int(fn[0, k])
        arity = sp.arities[f] if 0 <= f < sp.n_functions else 0
        return [int(s) - ni for s in src[0, k, :arity] if s >= ni]

    def visit(k: int) -> None:
        if not active[k]:
            active[k] = True
            for j in reads(k):
                visit(j)

    for s in outs[0]:
        if s >= ni:
            visit(int(s) - ni)
    nodes = [k for k in range(nn) if active[k]]
    levels = [-1] * nn
    if any(j >= k for k in nodes for j in reads(k)):
        for k in nodes:
            levels[k] = k + 1
        return active, levels
    for k in nodes:
        levels[k] = 1 + max([levels[j] for j in reads(k)], default=0)
    return active, levels


def test_walks_equal_a_plain_recursive_walk():
    rng = np.random.default_rng(14)
    for sp in spaces():
        pop = sp.sample(rng, 20)
        bad = pop[:5].copy()  # nodes that read at or after themselves
        bad[:, 1] = sp.n_inputs + rng.integers(0, sp.n_nodes, 5)
        bad[:, -1] = sp.n_inputs
        odd = pop[5:10].copy()  # source genes below 0 (read as inputs)
        kinds = sp.gene_kinds()
        odd[:, kinds == SOURCE] = np.where(rng.random(((kinds == SOURCE).sum(),)) < 0.3, -1,
                                           odd[:, kinds == SOURCE])
        for genome in np.concatenate([pop, bad, odd]):
            active, levels = _plain_active_levels(sp, genome)
            # The fast walks behind the decoder's seam, and its readable reference.
            for walked in (sp.decoder.walk(genome), sp.decoder.reference(genome)):
                assert walked.active(sp.n_nodes).tolist() == active
                if sp.mode == "feed-forward":
                    assert walked.levels(sp.n_nodes).tolist() == levels
            _, stage, nodes = sp.stages(genome[None])
            assert nodes.tolist() == [k for k in range(sp.n_nodes) if active[k]]
            assert stage.tolist() == ([levels[k] for k in nodes] if sp.mode == "feed-forward"
                                      else nodes.tolist())


def test_same_phenotype_and_diversity_equal_the_plain_comparisons():
    rng = np.random.default_rng(7)
    for sp in spaces():
        for _ in range(20):
            parent = sp.sample(rng, 1)[0]
            kids = sp.mutate_rate(rng, np.repeat(parent[None], 12, axis=0),
                                  float(rng.choice([0.01, 0.05, 0.3])))
            plain = np.all(sp.phenotype(kids) == sp.phenotype(parent[None]), axis=1)
            np.testing.assert_array_equal(sp.same_phenotype(parent, kids), plain)
            # A kid remembered with its parent's entry decodes as the parent does.
            for kid in kids[plain]:
                np.testing.assert_array_equal(sp.active(kid[None]), sp.active(parent[None]))
            for n in (1, 2, 5, 12):
                assert sp.diversity(kids[:n]) == categorical_diversity(kids[:n])


def _slot_order_outputs(enc: CGPEncoding, genomes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Every active node in slot order, one genome at a time."""
    sp, table = enc.space, enc.table
    fn, src, _, outs = sp.split(genomes)
    ni = sp.n_inputs
    out = []
    for i in range(len(genomes)):
        v = np.zeros((ni + sp.n_nodes, len(x)))
        v[:ni] = x.T
        act = sp.active(genomes[i : i + 1])[0]
        for k in np.flatnonzero(act):
            f = table[fn[i, k]]
            a = v[src[i, k, 0]][None] if f.arity else np.zeros((1, len(x)))
            b = v[src[i, k, 1]][None] if f.arity > 1 else a
            with np.errstate(all="ignore"):
                v[ni + k] = np.clip(f.fn(a, b, np.zeros((1, 1, 0)), np.zeros((1, 1))), -1e12,
                                    1e12)[0]
        out.append(v[outs[i]].T)
    return np.array(out)


@pytest.mark.parametrize("functions", ["boolean", "arithmetic"])
def test_levelled_kernel_equals_slot_order(functions):
    enc = CGPEncoding(CGPSettings(mode="feed-forward", functions=functions, rows=2,
                                  columns=30), IO)
    rng = np.random.default_rng(11)
    pop = enc.space.sample(rng, 40)
    x = rng.uniform(-1, 1, (9, 3))
    np.testing.assert_array_equal(enc.graphs(pop).run(x), _slot_order_outputs(enc, pop, x))
    # A "feed-forward" genome that reads forwards (not made by the space) keeps slot order.
    bad = pop[:1].copy()
    bad[0, 1] = enc.space.n_inputs + 5  # node 0 reads node 5
    bad[0, -2:] = enc.space.n_inputs  # both outputs read node 0
    levels = enc.space.levels(bad)[0]
    act = enc.space.active(bad)[0]
    assert (levels[act] == np.flatnonzero(act) + 1).all()
    np.testing.assert_array_equal(enc.graphs(bad).run(x), _slot_order_outputs(enc, bad, x))


def test_runs_that_pass_the_clip_bound_equal_slot_order():
    # Values beyond the bound make the kernel clip after every stage: as in slot order.
    enc = CGPEncoding(CGPSettings(mode="feed-forward", functions="arithmetic", rows=2,
                                  columns=30), IO)
    rng = np.random.default_rng(15)
    pop = enc.space.sample(rng, 40)
    for scale in (1.0, 1e5, 1e9):
        x = rng.uniform(-1, 1, (9, 3)) * scale
        out = enc.graphs(pop).run(x)
        np.testing.assert_array_equal(out, _slot_order_outputs(enc, pop, x))
    assert (np.abs(out) == 1e12).any()  # some did pass it
