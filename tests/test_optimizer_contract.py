"""The optimizer template: a subclass writes ``_ask``/``_tell``; counters, best so far,
stopping, call-order checks and state come from the base, for every optimizer alike."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from evobots.algorithms import Optimizer, OptimizerSettings
from evobots.algorithms.base import as_is
from evobots.genomes import RealSpace
from evobots.runs.statedata import decode, encode


class RandomSearch(Optimizer):
    """Samples a fresh population every generation; remembers the last batch's mean."""

    state_fields = {"last_mean": float, "history": as_is}

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.last_mean = 0.0
        self.history: list[float] = []

    def _ask(self) -> np.ndarray:
        return self.space.sample(self.rng, self.s.population)

    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        # The population, its fitness and origins are the base's: what was asked.
        self.last_mean = float(fitness.mean())
        self.history = [*self.history, self.last_mean]


SPACE = RealSpace.box(-1.0, 1.0, 3)


def sphere(genomes: np.ndarray) -> np.ndarray:
    return -np.sum(genomes**2, axis=1)


def make(**settings: Any) -> RandomSearch:
    return RandomSearch(SPACE, OptimizerSettings(**settings), np.random.default_rng(3))


def run(opt: Optimizer) -> list[float]:
    out = []
    while not opt.done:
        opt.tell(sphere(opt.ask()))
        out.append(opt.best_fitness)
    return out


def test_the_base_keeps_counters_and_the_best_so_far():
    opt = make(population=8, generations=5)
    bests = run(opt)
    assert opt.generation == 4 and opt.evaluations == 40
    assert opt.stop_reason() == "generations"
    assert bests == sorted(bests)  # best so far never gets worse
    assert opt.best_genome is not None
    assert sphere(opt.best_genome[None])[0] == opt.best_fitness
    gen, idx = opt.best_origin
    assert 0 <= gen <= 4 and 0 <= idx < 8


def test_target_fitness_and_stagnation_stop_any_optimizer():
    opt = make(population=20, generations=1000, target_fitness=-0.3)
    run(opt)
    assert opt.stop_reason() == "target_fitness" and opt.best_fitness >= -0.3
    assert opt.generation < 999
    opt = make(population=4, generations=100_000, stagnation=3)
    run(opt)
    assert opt.stop_reason() == "stagnation"
    assert opt.generation - opt.last_improvement == 3


def test_call_order_and_batch_size_are_checked():
    opt = make(population=4)
    with pytest.raises(RuntimeError, match="without ask"):
        opt.tell(np.zeros(4))
    asked = opt.ask()
    assert opt.ask() is asked  # asking again returns the same genomes
    with pytest.raises(ValueError, match="expected 4 fitness values, got 3"):
        opt.tell(np.zeros(3))


def test_state_is_data_and_resumes_bit_identically():
    whole = make(population=6, generations=12)
    expected = run(whole)
    first = make(population=6, generations=12)
    for _ in range(5):
        first.tell(sphere(first.ask()))
    first.ask()  # a pending ask is part of the state too
    data = encode(first.state())
    resumed = make(population=6, generations=12)
    resumed.load_state(decode(data))
    assert resumed.history == first.history and resumed.last_mean == first.last_mean
    rest = run(resumed)
    assert expected[5:] == rest
    assert resumed.state()["rng"] == whole.state()["rng"]
