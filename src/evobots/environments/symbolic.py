"""The literature's CGP benchmarks: even parity and Koza's symbolic regressions.

The environment scores a program on fitness cases, all cases of all individuals in one
run of the CGP kernel (:class:`evobots.controllers.cgp.Graphs`).

- ``parity``: even-N parity over all 2^N rows of N bits (0/1 values, the Boolean function
  set's domain); fitness is the fraction of rows answered right (output > 0.5 reads 1).
- ``koza-1`` (x⁴+x³+x²+x), ``koza-2`` (x⁵−2x³+x) and ``koza-3`` (x⁶−2x⁴+x²) on
  ``problem.points`` evenly spaced x in [-1, 1]; a point is a hit when the absolute error is
  below ``problem.tolerance``. Fitness is the fraction of hits plus ``0.001 / (1 + sum of
  absolute errors)``, which ranks misses by how far off they are and stays below 1 until
  every point is a hit.

Either way a fitness of 1.0 or more means solved, so the presets stop there
(``target_fitness = 1.0``) and ``best.json`` records the evaluations it took.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ..controllers.base import ControllerIO
from ..problem import Environment, EvalResult
from ..settings import Section

KOZA = {
    "koza-1": lambda x: x**4 + x**3 + x**2 + x,
    "koza-2": lambda x: x**5 - 2 * x**3 + x,
    "koza-3": lambda x: x**6 - 2 * x**4 + x**2,
}


class ProblemSection(Section):
    """``[problem]``: which benchmark."""

    kind: Literal["parity", "koza-1", "koza-2", "koza-3"] = "parity"
    #: Parity: the number of input bits.
    bits: int = Field(3, ge=1, le=16)
    #: Regression: the number of points in [-1, 1], and the error that counts as a hit.
    points: int = Field(20, ge=2, le=100_000)
    tolerance: float = Field(0.01, gt=0, le=10)


class SymbolicSettings(Section):
    problem: ProblemSection = Field(default_factory=ProblemSection)  # type: ignore[arg-type]


class Symbolic(Environment):
    """Fitness cases for CGP programs."""

    #: A pure function of the settings and each individual's key.
    seeded: ClassVar[bool] = False

    Settings = SymbolicSettings
    controllers: ClassVar[tuple[str, ...]] = ("cgp",)
    default_controller: ClassVar[str | None] = "cgp"

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        p = settings.problem
        if p.kind == "parity":
            rows = np.arange(2**p.bits)
            self.x = ((rows[:, None] >> np.arange(p.bits)) & 1).astype(np.float64)
            self.y = (self.x.sum(axis=1) % 2 == 0).astype(np.float64)
        else:
            self.x = np.linspace(-1.0, 1.0, p.points)[:, None]
            self.y = KOZA[p.kind](self.x[:, 0])

    def controller_io(self) -> ControllerIO:
        p = self.settings.problem
        names = (tuple(f"x{i}" for i in range(p.bits)) if p.kind == "parity" else ("x",))
        return ControllerIO(names, ("y",), 1.0, fixed_inputs=True)

    def outputs(self, genomes: np.ndarray) -> np.ndarray:
        """Each program's output on every case: (n, cases)."""
        from ..controllers.cgp import CGPEncoding

        enc = self.encoding
        assert isinstance(enc, CGPEncoding)
        return enc.graphs(genomes).run(self.x)[:, :, 0]

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        if len(genomes) == 0:
            return EvalResult(np.zeros(0))
        out = self.outputs(genomes)
        p = self.settings.problem
        if p.kind == "parity":
            right = (out > 0.5) == (self.y > 0.5)
            return EvalResult(right.mean(axis=1))
        err = np.abs(out - self.y[None, :])
        hits = (err < p.tolerance).mean(axis=1)
        return EvalResult(hits + 0.001 / (1.0 + err.sum(axis=1)))

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"problem": self.settings.problem.kind} | self.encoding.decode(genome)
