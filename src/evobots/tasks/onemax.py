"""OneMax: maximise the number of ones in a bit string (the classic GA benchmark)."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field

from ..genomes import BitSpace
from ..problem import EvalResult, Task
from ..settings import Section


class OneMaxSection(Section):
    bits: int = Field(100, ge=1, le=1_000_000)


class OneMaxSettings(Section):
    onemax: OneMaxSection = Field(default_factory=OneMaxSection)  # type: ignore[arg-type]


class OneMax(Task):
    name = "onemax"
    Settings = OneMaxSettings

    @property
    def space(self) -> BitSpace:
        return BitSpace(self.settings.onemax.bits)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        return EvalResult(genomes.sum(axis=1, dtype=np.int64).astype(np.float64))

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"ones": int(genome.sum()), "bits": int(genome.size),
                "string": "".join(map(str, genome.tolist()))}
