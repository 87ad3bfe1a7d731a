"""One (1+λ)-ES generation's arithmetic: numpy's readable reference, and the plain-Python
kernel that gives the same answer for the few rows of a generation.

A (1+4)-ES generation of a cheap problem lasts a fraction of a millisecond, and numpy's
per-call cost on five values dominated it; Python lists of five floats are quicker. The
run loop calls only :func:`generation`; :func:`reference_generation` is what it must equal
(``tests/test_es_step.py`` checks them against each other on random generations, NaN and
infinities included), and what it falls back to for large λ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .selection import beats, rank_values, ties

#: Generations up to this many rows take the plain-Python kernel.
SMALL_GENERATION = 16


@dataclass(frozen=True)
class Generation:
    """A generation's fitness and origin per row (row 0 the parent), and the child that
    would replace the parent: ``child`` (its index among the children), whether it is
    ``better`` than the parent (as row 0 scores now: re-evaluated, where the environment
    changes under it) or ``tie``s with it."""

    fitness: np.ndarray  # (n,) float64
    origin: np.ndarray  # (n, 2) int64: (generation, index) of each row's evaluation
    child: int
    better: bool
    tie: bool


def reference_generation(n: int, asked_rows: np.ndarray, values: np.ndarray,
                         parent_fitness: float, parent_origin: tuple[int, int],
                         generation: int) -> Generation:
    """The reference: rows not asked (``asked_rows`` are, in the order of ``values``) keep
    the parent's fitness and origin; the child picked is the last of the best (the ES
    drifts to the newest of equals), NaN ranking below everything
    (:func:`~evobots.algorithms.selection.rank_values`), and compared with row 0."""
    fit = np.full(n, parent_fitness, dtype=np.float64)
    origin = np.tile(np.array(parent_origin, dtype=np.int64), (n, 1))
    fit[asked_rows] = values
    origin[asked_rows, 0] = generation
    origin[asked_rows, 1] = np.arange(len(asked_rows))
    kids = fit[1:]
    order = rank_values(kids)
    i = len(kids) - 1 - int(np.argmax(order[::-1]))
    best, parent = float(kids[i]), float(fit[0])
    return Generation(fit, origin, i, beats(best, parent), ties(best, parent))


def generation(n: int, asked_rows: np.ndarray, values: np.ndarray, parent_fitness: float,
               parent_origin: tuple[int, int], generation: int) -> Generation:
    """:func:`reference_generation`, to the last bit; in plain Python for up to
    :data:`SMALL_GENERATION` rows."""
    if n > SMALL_GENERATION:
        return reference_generation(n, asked_rows, values, parent_fitness, parent_origin,
                                    generation)
    vals = values.tolist()  # kept as measured: NaN and ±inf are ranked, not replaced
    fits = [parent_fitness] * n
    origins = [*parent_origin] * n  # (generation, index) pairs, flat
    for j, (r, v) in enumerate(zip(asked_rows.tolist(), vals, strict=True)):
        fits[r] = v
        origins[2 * r : 2 * r + 2] = generation, j
    parent, kids = fits[0], fits[1:]
    if all(map(math.isfinite, fits)):
        # All finite: max and == are rank_values' argmax and ties.
        i = len(kids) - 1 - kids[::-1].index(max(kids))
        best = kids[i]
        better, tie = best > parent, best == parent
    else:
        order = rank_values(np.array(kids)).tolist()
        i = len(kids) - 1 - order[::-1].index(max(order))
        best = kids[i]
        better, tie = beats(best, parent), ties(best, parent)
    return Generation(np.array(fits, dtype=np.float64),
                      np.array(origins, dtype=np.int64).reshape(n, 2), i, better, tie)
