"""CMA-ES (the ``cmaes`` library behind our optimizer contract): it converges, keeps to the
bounds, restarts with larger populations (IPOP), and resumes bit-identically from data."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.algorithms.cmaes import CMAES, CMAESSettings
from evobots.errors import UserError
from evobots.genomes import BitSpace, RealSpace
from evobots.genomes.creature import CreatureSpace
from evobots.registry import OPTIMIZERS
from evobots.runs.statedata import decode, encode


def sphere(x: np.ndarray) -> np.ndarray:
    return -np.sum((x - 1.0) ** 2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return -(10 * x.shape[1] + np.sum(x**2 - 10 * np.cos(2 * np.pi * x), axis=1))


def run(opt: CMAES, f=sphere, log: list | None = None) -> CMAES:
    while not opt.done:
        asked = opt.ask()
        if log is not None:
            log.append(asked)
        opt.tell(f(asked))
    return opt


def make(space=None, seed=0, n=10, **kw) -> CMAES:
    space = space or RealSpace.box(-5.0, 5.0, n)
    return CMAES(space, CMAESSettings(**kw), np.random.default_rng(seed))


def test_it_is_registered_in_one_line():
    assert OPTIMIZERS.get("cma-es") is CMAES


def test_sphere_converges_and_every_genome_keeps_to_its_bounds():
    log: list[np.ndarray] = []
    opt = run(make(population=12, generations=150), log=log)
    assert opt.best_fitness > -1e-6
    assert np.allclose(opt.best_genome, 1.0, atol=1e-3)
    allx = np.concatenate(log)
    assert allx.min() >= -5.0 and allx.max() <= 5.0
    assert opt.evaluations == 12 * (opt.generation + 1)


def test_bounds_hold_when_the_optimum_lies_outside_them():
    space = RealSpace((0.0, 0.0, 0.0), (0.5, 2.0, 3.0))
    log: list[np.ndarray] = []
    opt = run(make(space, population=8, generations=60), log=log)  # optimum at 1: clipped
    allx = np.concatenate(log)
    assert (allx >= space.lo).all() and (allx <= space.hi).all()
    assert np.allclose(opt.best_genome, [0.5, 1.0, 1.0], atol=1e-2)


def test_ipop_restarts_double_the_population_and_beat_one_search_on_rastrigin():
    plain, ipop = [], []
    for seed in range(5):
        plain.append(run(make(seed=seed, n=4, population=8, generations=500), rastrigin))
        asked: list[np.ndarray] = []
        ipop.append(run(make(seed=seed, n=4, population=8, generations=500, restarts=6),
                        rastrigin, asked))
        # Each search asks 8 x 2^k genomes a generation, k = 0, 1, ... in turn (a run may
        # end just as a restart begins, before its first ask).
        sizes = [len(a) for a in asked]
        searches = [sizes[0]] + [b for a, b in zip(sizes, sizes[1:], strict=False) if b != a]
        assert searches == [8 * 2**k for k in range(len(searches))]
        assert ipop[-1].restart in (len(searches) - 1, len(searches))
    assert all(o.stop_reason() == "converged" for o in plain)
    assert max(o.restart for o in ipop) >= 1
    # One search stops in a local optimum of the 4-D Rastrigin; restarts find better ones.
    assert all(b.best_fitness >= a.best_fitness for a, b in zip(plain, ipop, strict=True))
    assert np.median([o.best_fitness for o in ipop]) > np.median([o.best_fitness
                                                                  for o in plain]) + 1


def test_the_diagonal_search_outpaces_the_full_one_on_many_genes_of_different_scales():
    # An ellipsoid of 60 genes whose scales span 1 to 100: separable CMA-ES learns the
    # scales with n-times larger rates, full CMA-ES needs far more generations for its
    # n^2 covariance entries; both from the same starts, population and budget.
    n = 60
    scale = 100.0 ** (np.arange(n) / (n - 1))

    def ellipsoid(x: np.ndarray) -> np.ndarray:
        return -np.sum((scale * (x - 1.0)) ** 2, axis=1)

    full, diag = [], []
    for seed in range(3):
        for out, cov in ((full, "full"), (diag, "diagonal")):
            opt = run(make(n=n, seed=seed, population=12, generations=800, sigma=0.3,
                           covariance=cov), ellipsoid)
            assert opt.generation == 800 - 1
            out.append(opt.best_fitness)
    assert min(diag) > max(full), (diag, full)  # every diagonal run beats every full one
    assert 10 * np.median(diag) > np.median(full), (diag, full)  # by a factor of ten


def test_a_stalled_search_restarts_long_before_the_library_would_stop_it():
    # A plateau that still tilts a little: the library's tests see the fitness moving and
    # go on; its best rises by far less than the tolerance, so ``stall`` restarts it.
    def plateau(x: np.ndarray) -> np.ndarray:
        return -1000.0 - 1e-3 * np.sum(x**2, axis=1)

    waits = make(seed=1, population=8, generations=60, restarts=5)
    run(waits, plateau)
    assert waits.restart == 0
    for stall in (5, 10):
        asked: list[np.ndarray] = []
        opt = run(make(seed=1, population=8, generations=60, restarts=5, stall=stall,
                       stall_tolerance=1e-3), plateau, asked)
        sizes = [len(a) for a in asked]
        first = sizes.index(16)  # the first generation of the second search
        assert first == stall + 1  # generation 0 sets the mark; ``stall`` more without a rise
        assert opt.restart >= 2


def test_nan_and_inf_fitness_rank_last_and_first():
    opt = make(population=6, generations=3)
    asked = opt.ask()
    f = sphere(asked)
    f[0], f[1], f[2] = np.nan, -np.inf, np.inf
    opt.tell(f)
    assert opt.best_fitness == np.inf and opt.best_origin == (0, 2)
    opt.tell(sphere(opt.ask()))  # the search goes on


@pytest.mark.parametrize(("restarts", "covariance", "stall"), [
    (0, "full", 0), (3, "full", 0), (3, "diagonal", 0), (6, "full", 8)])
def test_state_is_data_and_resume_is_bit_identical(restarts, covariance, stall):
    kw = {"population": 6, "generations": 120, "restarts": restarts, "covariance": covariance,
          "stall": stall, "stall_tolerance": 0.05}
    whole: list[np.ndarray] = []
    run(make(seed=4, **kw), rastrigin, whole)
    first = make(seed=4, **kw)
    head: list[np.ndarray] = []
    for _ in range(70):
        head.append(first.ask())
        first.tell(rastrigin(head[-1]))
    data = encode(first.state())  # refuses anything that is not plain data or arrays
    again = make(seed=4, **kw)
    again.load_state(decode(data))
    tail: list[np.ndarray] = []
    run(again, rastrigin, tail)
    assert len(head) + len(tail) == len(whole)
    for a, b in zip(head + tail, whole, strict=True):
        assert np.array_equal(a, b)


def test_fixed_size_creature_dna_is_real_and_variable_dna_is_refused():
    fixed = CreatureSpace(max_genes=3, min_genes=3, start_genes=3)
    opt = make(fixed, population=6, generations=2)
    genomes = opt.ask()
    assert genomes.shape == (6, fixed.width)
    assert (genomes >= 0).all() and (genomes < 1).all()
    assert (fixed.gene_counts(genomes) == 3).all()
    with pytest.raises(UserError, match="fixed-length real genes"):
        make(CreatureSpace(max_genes=4, min_genes=1, start_genes=2))
    with pytest.raises(UserError, match="BitSpace has none"):
        make(BitSpace(8))
