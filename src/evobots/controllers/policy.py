"""Linear and small MLP policies: a weight vector per genome, outputs in [-1, 1].

The ``[controller] kind = "linear"`` and ``kind = "mlp"`` parts, for any environment with a
:class:`ControllerIO`: the policy reads the sensor vector (an environment that normalises
its observations, as Gymnasium's does, hands them over normalised, as Mania, Guy and Recht's
ARS does) and writes one value per output, clipped (linear) or squashed by tanh (MLP) to
[-1, 1], which the environment maps onto its actuators. A genome is the flattened weights
and biases, layer after layer, each weight matrix ``(inputs, outputs)`` in row order, so a
whole population is computed with one ``einsum`` per layer and control step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from ..genomes import RealSpace
from ..settings import Section
from .base import ArrayController, ControllerIO, Encoding


@dataclass(frozen=True)
class Layers:
    """The shapes of a policy's layers: ``sizes`` = (inputs, hidden..., outputs)."""

    sizes: tuple[int, ...]

    @property
    def width(self) -> int:
        """Genes: every layer's weights and biases."""
        return sum(a * b + b for a, b in zip(self.sizes, self.sizes[1:], strict=False))

    def split(self, genomes: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each layer's ``(n, in, out)`` weights and ``(n, out)`` biases of a population."""
        pop = np.atleast_2d(np.asarray(genomes, dtype=np.float64))
        if pop.shape[1] != self.width:
            raise ValueError(f"a policy of layers {self.sizes} has {self.width} genes, got "
                             f"{pop.shape[1]}")
        out, at = [], 0
        for a, b in zip(self.sizes, self.sizes[1:], strict=False):
            w = pop[:, at:at + a * b].reshape(len(pop), a, b)
            at += a * b
            out.append((w, pop[:, at:at + b]))
            at += b
        return out


class Policy(ArrayController):
    """A batch of feed-forward policies: tanh hidden layers, then a linear layer whose
    outputs are clipped (``squash = "clip"``) or tanh-squashed to [-1, 1]."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], squash: str) -> None:
        self.layers = layers
        self.squash = squash
        self.shape = (layers[0][0].shape[0], layers[-1][0].shape[2])

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        x = np.asarray(sensors, dtype=np.float64)
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = np.einsum("ni,nio->no", x, w) + b
            if i < last:
                x = np.tanh(x)
        return np.tanh(x) if self.squash == "tanh" else np.clip(x, -1.0, 1.0)

    def take(self, rows: np.ndarray) -> Policy:
        return Policy([(w[rows], b[rows]) for w, b in self.layers], self.squash)


class LinearSettings(Section):
    """``[controller] kind = "linear"``: outputs = clip(W · sensors + b)."""

    kind: Literal["linear"] = "linear"
    #: Every weight and bias lies in [-bound, bound].
    bound: float = Field(1.0, gt=0, le=1000, allow_inf_nan=False)
    #: Gaussian mutation step, as a fraction of each gene's range.
    sigma: float = Field(0.1, gt=0, le=1)
    #: Generation 0: "zero" (ARS's start: the first genome all zeros, the rest Gaussian
    #: about it with ``sigma``; CMA-ES centres its first search there) or "uniform" over
    #: [-bound, bound].
    init: Literal["zero", "uniform"] = "zero"


class MLPSettings(LinearSettings):
    """``[controller] kind = "mlp"``: tanh hidden layers of these sizes, tanh outputs."""

    kind: Literal["mlp"] = "mlp"  # type: ignore[assignment]
    hidden: list[Annotated[int, Field(ge=1, le=4096)]] = Field(
        default_factory=lambda: [16], min_length=1, max_length=8)


class LinearEncoding(Encoding):
    """A linear policy per genome (ARS's policy class, with its outputs clipped)."""

    Settings = LinearSettings
    squash = "clip"

    def __init__(self, settings: LinearSettings, io: ControllerIO) -> None:
        super().__init__(settings, io)
        hidden = tuple(getattr(settings, "hidden", ()))
        self.layers = Layers((io.n_inputs, *hidden, io.n_outputs))

    @property
    def space(self) -> RealSpace:
        b = self.settings.bound
        return RealSpace.box(-b, b, self.layers.width, self.settings.sigma)

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.settings.init == "uniform":
            return self.space.sample(rng, n)
        b, width = self.settings.bound, self.layers.width
        pop = rng.normal(0.0, self.settings.sigma * 2 * b, (n, width))
        pop[0] = 0.0
        return np.clip(pop, -b, b)

    def controller(self, genomes: np.ndarray, keys: np.ndarray | None = None) -> Policy:
        return Policy(self.layers.split(genomes), self.squash)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"layers": list(self.layers.sizes), "squash": self.squash,
                "weights": [{"w": np.round(w[0], 6).tolist(), "b": np.round(b[0], 6).tolist()}
                            for w, b in self.layers.split(genome)]}


class MLPEncoding(LinearEncoding):
    """A small multi-layer perceptron per genome (tanh units)."""

    Settings = MLPSettings  # type: ignore[assignment]
    squash = "tanh"
