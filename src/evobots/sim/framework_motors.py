"""The coursework framework's motors (seed 001): its ``Motor.get_output`` for every joint
of one creature, with the framework's own phase arithmetic, so compat runs step its motors
as it does."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FrameworkMotors:
    """The framework's ``Motor`` objects of one creature: ``output()`` advances every
    joint's phase once and returns the targets, computed as ``Motor.get_output`` does."""

    pulse: tuple[bool, ...]
    freq: tuple[float, ...]

    def __post_init__(self) -> None:
        self.phase = [0.0] * len(self.freq)

    def output(self) -> list[float]:
        out = []
        two_pi = np.pi * 2
        for j, f in enumerate(self.freq):
            ph = (self.phase[j] + f) % two_pi
            self.phase[j] = ph
            if self.pulse[j]:
                out.append(1.0 if ph < np.pi else -1.0)
            else:
                out.append(float(np.sin(ph)))
        return out
