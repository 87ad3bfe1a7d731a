"""OneMax: maximise the ones in a bit string (the classic GA benchmark), optionally noisy."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..genomes import BitSpace
from ..problem import Environment, EvalResult, rng_for
from ..settings import Section

#: Stream of rng_for used for the evaluation noise.
NOISE_STREAM = 1


class OneMaxSection(Section):
    bits: int = Field(100, ge=1, le=1_000_000)
    #: Standard deviation of Gaussian noise added to every evaluation (noisy OneMax); each
    #: individual's noise comes from its own evaluation key, so it is reproducible.
    noise: float = Field(0.0, ge=0.0)


class OneMaxSettings(Section):
    onemax: OneMaxSection = Field(default_factory=OneMaxSection)  # type: ignore[arg-type]


class OneMax(Environment):
    #: A pure function of the settings and each individual's key.
    seeded: ClassVar[bool] = False
    Settings = OneMaxSettings

    @property
    def space(self) -> BitSpace:
        return BitSpace(self.settings.onemax.bits)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        ones = genomes.sum(axis=1, dtype=np.int64).astype(np.float64)
        sigma = self.settings.onemax.noise
        if sigma > 0:
            ones += sigma * np.array([rng_for(k, NOISE_STREAM).standard_normal() for k in keys])
        return EvalResult(ones)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"ones": int(genome.sum()), "bits": int(genome.size),
                "string": "".join(map(str, genome.tolist()))}
