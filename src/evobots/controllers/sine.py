"""Parametric sine gaits: the thesis's earlier control system and the baseline for CGP.

Each joint follows ``target_j(t) = clip(offset_j + amplitude_j · sin(2π (f_j t + phase_j)))``
in [-1, 1] of its range (seed 002, 3.3.1: "a simple parametrized sine wave control system
that sends a different signal to each joint"). The frequency can be shared by all joints (a
single gait rhythm, the default) or evolved per joint. :class:`SineGenome` lays the
parameters out as a real-valued genome; :class:`SineGait` is the open-loop controller batch;
:class:`FeedbackSine` adds a linear sensor feedback term, a closed-loop controller of the
same family (used by the throughput benchmark and tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..genomes import RealSpace
from ..settings import Section
from .base import (
    ArrayController,
    Controller,
    ControllerIO,
    Encoding,
    Symmetry,
    at_most,
    coupling,
)

TWO_PI = 2.0 * np.pi


class SineGait(ArrayController):
    """Open-loop sine targets; every parameter array is ``(n, J)`` (frequency in Hz, phase in
    cycles)."""

    reads_sensors = False

    def __init__(self, amplitude: np.ndarray, frequency: np.ndarray, phase: np.ndarray,
                 offset: np.ndarray | None = None) -> None:
        self.amplitude = np.atleast_2d(np.asarray(amplitude, dtype=np.float64))
        shape = self.shape = self.amplitude.shape
        self.frequency = np.broadcast_to(np.asarray(frequency, dtype=np.float64), shape)
        self.phase = np.broadcast_to(np.asarray(phase, dtype=np.float64), shape)
        self.offset = (np.zeros(shape) if offset is None
                       else np.broadcast_to(np.asarray(offset, dtype=np.float64), shape))

    def targets(self, times: np.ndarray) -> np.ndarray:
        """``(n, T, J)`` targets at ``times``."""
        t = np.asarray(times, dtype=np.float64)[None, :, None]
        arg = TWO_PI * (self.frequency[:, None, :] * t + self.phase[:, None, :])
        out = self.offset[:, None, :] + self.amplitude[:, None, :] * np.sin(arg)
        return np.clip(out, -1.0, 1.0)

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        return self.targets(np.array([t]))[:, 0, :]

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        return self.targets(times)

    def take(self, rows: np.ndarray) -> SineGait:
        return SineGait(self.amplitude[rows], self.frequency[rows], self.phase[rows],
                        self.offset[rows])


class FeedbackSine(Controller):
    """A sine gait plus ``gain @ (sensors - 0.5)``: closed-loop, reads every control step.

    ``gain`` is ``(n, J, S)``. With a zero gain it produces exactly the sine's targets, which
    the tests use to check that the closed-loop and open-loop paths agree bit for bit.
    """

    reads_sensors = True

    def __init__(self, sine: SineGait, gain: np.ndarray) -> None:
        self.sine = sine
        self.gain = np.asarray(gain, dtype=np.float64)

    @property
    def n(self) -> int:
        return self.sine.n

    @property
    def n_outputs(self) -> int:
        return self.sine.n_outputs

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        base = self.sine(t, sensors)
        fb = (self.gain * (np.asarray(sensors)[:, None, :] - 0.5)).sum(axis=2)
        return np.asarray(np.clip(base + fb, -1.0, 1.0))

    def take(self, rows: np.ndarray) -> FeedbackSine:
        return FeedbackSine(self.sine.take(rows), self.gain[rows])


@dataclass(frozen=True)
class SineGenome:
    """The genome of a sine gait for ``joints`` joints.

    Layout: frequency (1 if shared, else one per joint), then per joint amplitude, phase and
    (if ``offsets``) offset. Bounds: frequency in ``frequency`` Hz, amplitude in [0, 1],
    phase in [0, 1) cycles, offset in [-1, 1].
    """

    joints: int
    shared_frequency: bool = True
    offsets: bool = True
    frequency: tuple[float, float] = (0.2, 2.0)
    sigma: float = 0.1

    @property
    def n_freq(self) -> int:
        return 1 if self.shared_frequency else self.joints

    @property
    def width(self) -> int:
        return self.n_freq + self.joints * (3 if self.offsets else 2)

    def space(self) -> RealSpace:
        j = self.joints
        lo = [self.frequency[0]] * self.n_freq + [0.0] * j + [0.0] * j
        hi = [self.frequency[1]] * self.n_freq + [1.0] * j + [1.0] * j
        if self.offsets:
            lo += [-1.0] * j
            hi += [1.0] * j
        return RealSpace(tuple(lo), tuple(hi), self.sigma)

    def split(self, pop: np.ndarray) -> dict[str, np.ndarray]:
        pop = np.atleast_2d(np.asarray(pop, dtype=np.float64))
        if pop.shape[1] != self.width:
            raise ValueError(f"sine genome has {self.width} genes, got {pop.shape[1]}")
        j, f = self.joints, self.n_freq
        out = {
            "frequency": np.broadcast_to(pop[:, :f], (len(pop), j)).copy(),
            "amplitude": pop[:, f : f + j],
            "phase": pop[:, f + j : f + 2 * j],
        }
        out["offset"] = pop[:, f + 2 * j : f + 3 * j] if self.offsets else np.zeros((len(pop), j))
        return out

    def controller(self, pop: np.ndarray) -> SineGait:
        p = self.split(pop)
        return SineGait(p["amplitude"], p["frequency"], p["phase"], p["offset"])

    def describe(self, genome: np.ndarray, names: tuple[str, ...] | None = None) -> dict[str, Any]:
        p = self.split(genome[None] if np.ndim(genome) == 1 else genome)
        names = names or tuple(f"j{i}" for i in range(self.joints))
        def hz(i: int) -> dict[str, float]:
            return {"frequency_hz": round(float(p["frequency"][0, i]), 4)}

        joints = {
            name: {k: round(float(p[k][0, i]), 4) for k in ("amplitude", "phase", "offset")}
            | ({} if self.shared_frequency else hz(i))
            for i, name in enumerate(names)
        }
        head = hz(0) if self.shared_frequency else {}
        return head | {"joints": joints}


class SineSettings(Section):
    """``[controller] kind = "sine"``: the sine-gait genome."""

    kind: Literal["sine"] = "sine"
    #: Couple the outputs: a follower joint moves as its leader, its phase offset by the
    #: coupling's (half a cycle between the pairs of a trot), and has no genes of its own.
    symmetry: Symmetry = "free"
    shared_frequency: bool = True
    offsets: bool = True
    min_hz: float = Field(0.2, gt=0, le=20)
    max_hz: float = Field(2.0, gt=0, le=20)
    #: Gaussian mutation step, as a fraction of each gene's range.
    sigma: float = Field(0.1, gt=0, le=1)

    @model_validator(mode="after")
    def _hz(self) -> SineSettings:
        at_most("min_hz", self.min_hz, "max_hz", self.max_hz)
        return self


class SineEncoding(Encoding):
    """An open-loop sine gait per output (it reads no sensors); with ``symmetry``, one per
    free output, the coupled ones following their leaders."""

    Settings = SineSettings

    def __init__(self, settings: SineSettings, io: ControllerIO) -> None:
        super().__init__(settings, io)
        s = settings
        self.coupled = coupling(io, s.symmetry)
        followers = {f for f, _, _ in self.coupled}
        #: The outputs with genes of their own, in output order.
        self.free = np.array([j for j in range(io.n_outputs) if j not in followers],
                             dtype=np.int64)
        self.genome = SineGenome(len(self.free), s.shared_frequency, s.offsets,
                                 (s.min_hz, s.max_hz), s.sigma)

    @property
    def space(self) -> RealSpace:
        return self.genome.space()

    def parameters(self, genomes: np.ndarray) -> dict[str, np.ndarray]:
        """Every output's ``(n, J)`` frequency, amplitude, phase and offset: a follower's
        are its leader's, its phase shifted by the coupling's offset."""
        p = self.genome.split(genomes)
        if not self.coupled:
            return p
        n, full = len(p["amplitude"]), {}
        for k, v in p.items():
            full[k] = np.zeros((n, self.io.n_outputs))
            full[k][:, self.free] = v
        for f, lead, phase in self.coupled:
            for k in full:
                full[k][:, f] = full[k][:, lead]
            full["phase"][:, f] = np.mod(full["phase"][:, lead] + phase, 1.0)
        return full

    def controller(self, genomes: np.ndarray, keys: np.ndarray | None = None) -> SineGait:
        p = self.parameters(genomes)
        return SineGait(p["amplitude"], p["frequency"], p["phase"], p["offset"])

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        names = tuple(self.io.outputs[j] for j in self.free)
        out = self.genome.describe(genome, names)
        if self.coupled:
            out["symmetry"] = self.settings.symmetry
            out["followers"] = {self.io.outputs[f]: {"leader": self.io.outputs[lead],
                                                     "phase_offset": phase}
                                for f, lead, phase in self.coupled}
        return out
