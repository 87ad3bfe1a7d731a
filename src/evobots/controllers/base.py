"""The one controller interface of every simulator, and the encodings that build controllers.

A controller maps ``(time, sensor vector) -> outputs``. A controller object holds a *batch*
of ``n`` controllers, one per individual, so that a whole population is computed with one
numpy call per control step: ``sensors`` is ``(n, S)`` and the result ``(n, O)``. What the
outputs mean is the simulator's business, named in its :class:`ControllerIO`: for a physics
body they are joint targets, fractions of each joint's range (-1 = lower limit, +1 = upper,
0 = middle) that the backend maps onto the joints; for seed 000's 2-D field robot they are
its forward speed and turn rate.

A controller that reads no sensors (``reads_sensors = False``) is open-loop: it returns its
whole target sequence from :meth:`Controller.open_loop`, which lets the backend simulate the
batch in C from start to end. Closed-loop controllers are called every control step with the
processed readings of :class:`evobots.sim.sensors.SensorLayout` (never the anti-cheat sensor).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from ..artifacts import Artifact
from ..errors import UserError
from ..genomes import GenomeSpace


class Controller(ABC):
    """A batch of ``n`` controllers with ``n_outputs`` outputs each."""

    reads_sensors: bool = True

    @property
    @abstractmethod
    def n(self) -> int:
        """Batch size (individuals)."""

    @property
    @abstractmethod
    def n_outputs(self) -> int:
        """Outputs (joint targets, motor commands) per individual."""

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless controllers need none
        """Forget any internal state before a new episode."""

    @abstractmethod
    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        """Outputs ``(n, n_outputs)`` at time ``t`` (s) from ``sensors (n, S)``."""

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        """The targets ``(n, len(times), n_outputs)`` at ``times``, if they do not depend on
        sensors; None otherwise."""
        return None

    @abstractmethod
    def take(self, rows: np.ndarray) -> Controller:
        """The controllers of the given rows, as a batch of their own."""


class Wrapped(Controller):
    """A controller batch around another (``inner``): its size, its outputs, its reset and
    whether it reads sensors are the inner batch's unless a subclass says otherwise."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.reads_sensors = inner.reads_sensors

    @property
    def n(self) -> int:
        return self.inner.n

    @property
    def n_outputs(self) -> int:
        return self.inner.n_outputs

    def reset(self) -> None:
        self.inner.reset()


class ArrayController(Controller):
    """A batch held as ``(n, J)`` parameter arrays, a row per individual and a column per
    output: ``n`` and ``n_outputs`` are their :attr:`shape`, which the subclass sets."""

    shape: tuple[int, ...]

    @property
    def n(self) -> int:
        return self.shape[0]

    @property
    def n_outputs(self) -> int:
        return self.shape[1]


class Constant(ArrayController):
    """Fixed targets (useful as a baseline and for tests): ``targets (n, J)``."""

    reads_sensors = False

    def __init__(self, targets: np.ndarray) -> None:
        self.targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
        self.shape = self.targets.shape

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        return self.targets.copy()

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        return np.repeat(self.targets[:, None, :], len(times), axis=1)

    def take(self, rows: np.ndarray) -> Constant:
        return type(self)(self.targets[rows])


class Schedule(Controller):
    """A hand-written target sequence shared by the batch: ``fn(t) -> (J,)`` targets."""

    reads_sensors = False

    def __init__(self, fn: Callable[[float], object], n_outputs: int, n: int = 1) -> None:
        self.fn = fn
        self._n, self._j = n, n_outputs

    @property
    def n(self) -> int:
        return self._n

    @property
    def n_outputs(self) -> int:
        return self._j

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        row = np.asarray(self.fn(t), dtype=np.float64)
        return np.tile(row, (self._n, 1))

    def open_loop(self, times: np.ndarray) -> np.ndarray:
        seq = np.array([self.fn(float(t)) for t in times], dtype=np.float64)
        return np.repeat(seq[None], self._n, axis=0)

    def take(self, rows: np.ndarray) -> Schedule:
        return Schedule(self.fn, self._j, len(np.asarray(rows)))


def at_most(low: str, lo: float, high: str, hi: float) -> None:
    """The ``ValueError`` of a settings check when ``controller.<low>`` (``lo``) is above
    ``controller.<high>`` (``hi``), in the words the config's errors use."""
    if lo > hi:
        raise ValueError(f"controller.{low} = {lo:g}: must be <= controller.{high} = {hi:g}")


@dataclass(frozen=True)
class ControllerIO:
    """What a simulator offers a controller: its inputs, its outputs and its control step."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    #: Seconds between two control steps.
    dt: float
    #: The inputs are the problem itself (fitness cases: parity rows, regression points),
    #: so a controller always reads them, whatever its settings say about sensors.
    fixed_inputs: bool = False
    #: Ways the outputs can be coupled (``controller.symmetry``), by name: each follower
    #: output as (follower, leader, phase offset in cycles), positions in ``outputs``. A
    #: quadruped offers its legs' trot, pace, bound and mirror.
    couplings: dict[str, tuple[tuple[int, int, float], ...]] = field(default_factory=dict)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)


class Encoding(ABC):
    """From genomes to a controller batch: a genome space plus its decoding.

    ``Settings`` is the pydantic model of the config's ``[controller]`` section; its
    ``kind`` field names the registered encoding. Environments build the encoding from that
    section and their :class:`ControllerIO`, and never know which kind it is.
    """

    #: Set by the registry: the name this encoding was registered under.
    registered_name: ClassVar[str] = ""
    Settings: ClassVar[type[Any]]
    #: Code formats its :meth:`artifacts` are rendered to (``evobots export --format``).
    export_formats: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: Any, io: ControllerIO) -> None:
        self.settings = settings
        self.io = io

    @property
    @abstractmethod
    def space(self) -> GenomeSpace:
        """The genome space of this controller family."""

    @abstractmethod
    def controller(self, genomes: np.ndarray, keys: np.ndarray | None = None) -> Controller:
        """The controllers of a batch of genomes (``keys`` seed any random choices)."""

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        """A human-readable phenotype of one genome, for best.json."""
        return {}

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Generation 0 (its first row is where CMA-ES centres its first search): random
        over the genome space unless the encoding knows a better start."""
        return self.space.sample(rng, n)

    def artifacts(self, genome: np.ndarray, note: str = "") -> list[Artifact]:
        """What shows or carries one genome's controller (a CGP graph, drawn as a diagram
        and written as code for :attr:`export_formats`), for report/ to render; ``note``
        says where it came from."""
        return []


#: ``controller.symmetry``: free joints, or a coupling the environment offers
#: (:attr:`ControllerIO.couplings`; the quadruped's legs: seed 002, 5.1.1 and 5.2.1).
Symmetry = Literal["free", "trot", "pace", "bound", "mirror"]


def coupling(io: ControllerIO, symmetry: str) -> tuple[tuple[int, int, float], ...]:
    """The (follower, leader, phase) rows of ``controller.symmetry``, or a one-line error
    when the environment offers no such coupling."""
    if symmetry == "free":
        return ()
    if symmetry not in io.couplings:
        offered = ", ".join(["free", *io.couplings])
        raise UserError(f"controller.symmetry = {symmetry!r}: this environment's outputs "
                        f"couple as {offered}")
    return io.couplings[symmetry]
