"""The ``[controller] kind = "cgp"`` part: CGP settings, the controller batch and the encoding.

The graphs run on the batch kernel of :mod:`evobots.controllers.cgp_kernel` (re-exported
here: :class:`Graphs`, :class:`StepKernel`, :func:`node_params`, :data:`BIG`). Graph inputs
are the environment's sensors (or 0.5 each when ``controller.sensors`` is off, seed 002
3.3.1; a list such as ``["joints"]`` names the sensor groups to read where the environment
offers a choice), outputs are clipped to [-1, 1] (``controller.output_scaling = "clip"``) or
scaled onto it by tanh (``"tanh"``: seed 002, 3.3.1, "both the inputs and outputs of the
graph are scaled to between -1 and +1"; the thesis names no map, see docs/thesis.md). A
graph that reads no sensors is a function of time only, so its whole output sequence is
computed up front for the batch and simulated open loop. :meth:`CGPController.reset`
forgets a recurrent graph's node values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..artifacts import Artifact
from ..errors import UserError
from ..genomes.cgp import MODES, CGPSpace, Mode
from ..settings import Section
from .base import Controller, ControllerIO, Encoding, Symmetry, coupling
from .cgp_functions import FUNCTION_SETS, Function, function_table
from .cgp_graph import ActiveGraph, active_graph, describe
from .cgp_kernel import BIG, Graphs, StepKernel, node_params

__all__ = ["BIG", "DEFAULT_INPUT", "CGPController", "CGPEncoding", "CGPProgram",
           "CGPSettings", "FunctionSetName", "Graphs", "OutputScaling", "StepKernel",
           "node_params", "scale_outputs"]

#: The value of a graph input whose sensor is off (seed 002, 3.3.1).
DEFAULT_INPUT = 0.5


# ---------------------------------------------------------------------------- config
FunctionSetName = Literal["basic", "const", "const-integer", "compare", "sincos", "log",
                          "two-sine", "two-sine-shared", "boolean", "boolean-xor",
                          "arithmetic"]
#: How graph outputs become actuator values in [-1, 1]: clipped, or scaled by tanh.
OutputScaling = Literal["clip", "tanh"]


def scale_outputs(x: np.ndarray, how: OutputScaling) -> np.ndarray:
    """Graph outputs as actuator values in [-1, 1] (``controller.output_scaling``)."""
    return np.tanh(x) if how == "tanh" else np.clip(x, -1.0, 1.0)


class CGPSettings(Section):
    """``[controller] kind = "cgp"``: the graph's shape, functions and mutation."""

    kind: Literal["cgp"] = "cgp"
    rows: int = Field(5, ge=1, le=1000)
    columns: int = Field(5, ge=1, le=100_000)
    #: Feed-forward: columns back a node may read (unset: all earlier columns).
    levels_back: int | None = Field(None, ge=1, le=100_000)
    #: "cyclic" is seed 002's mode (3.3.1).
    mode: Mode = "cyclic"
    #: Recurrent mode: the chance that a mutated connection gene becomes recurrent.
    recurrent_probability: float = Field(0.1, ge=0, le=1)
    #: One named set, or several combined (``["sincos", "two-sine"]``).
    functions: FunctionSetName | list[FunctionSetName] = "basic"
    #: Graph inputs: the environment's sensors; off, each input is 0.5 (seed 002, 3.3.1).
    #: A list names the sensor groups to read (the quadruped's: joints, touch, rays).
    sensors: bool | list[str] = False
    #: Outputs to [-1, 1]: "clip", or "tanh" (seed 002, 3.3.1: outputs "scaled").
    output_scaling: OutputScaling = "clip"
    #: Inputs without sensors (seed 002 has eight).
    inputs: int = Field(8, ge=1, le=1000)
    #: Quantisation of node parameters (wave attack and decay, constants).
    param_levels: int = Field(256, ge=2, le=2**31)
    #: Couple the outputs (seed 002, 5.2.1): the graph has outputs for the leaders only; a
    #: follower in phase takes its leader's target, one half a cycle apart its reflection
    #: about mid-range (a half-cycle shift of any oscillation symmetric about its middle:
    #: a graph has no one period to shift by, each wave node having its own).
    symmetry: Symmetry = "free"

    @field_validator("functions")
    @classmethod
    def _some(cls, v: Any) -> Any:
        if isinstance(v, list) and not v:
            raise ValueError("controller.functions: name at least one function set (one of "
                             f"{', '.join(FUNCTION_SETS)})")
        return v

    @field_validator("sensors")
    @classmethod
    def _groups(cls, v: Any) -> Any:
        if isinstance(v, list) and (not v or len(set(v)) != len(v)):
            raise ValueError("controller.sensors: name each sensor group once (or give true "
                             "or false)")
        return v

    @model_validator(mode="after")
    def _modes(self) -> CGPSettings:
        if self.mode not in MODES:  # pragma: no cover - Literal already checks
            raise ValueError(f"controller.mode = {self.mode!r}")
        return self

    def table(self) -> tuple[Function, ...]:
        return function_table(self.functions)

    def space(self, n_inputs: int, n_outputs: int) -> CGPSpace:
        table = self.table()
        uses = tuple(f.params for f in table)
        return CGPSpace(n_inputs, n_outputs, self.rows, self.columns,
                        tuple(f.arity for f in table), self.levels_back, self.mode,
                        2 if any(uses) else 0, self.param_levels, self.recurrent_probability,
                        uses)


# ---------------------------------------------------------------------------- controller
class CGPController(Controller):
    """A batch of CGP graphs driving a simulator: inputs are its sensors (or 0.5 each),
    outputs its actuators, clipped or scaled to [-1, 1] (``scaling``)."""

    def __init__(self, graphs: Graphs, reads_sensors: bool, n_inputs: int,
                 scaling: OutputScaling = "clip",
                 expand: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.graphs = graphs
        self.reads_sensors = reads_sensors
        self.n_inputs = n_inputs
        self.scaling: OutputScaling = scaling
        #: Coupled outputs: per output, the graph output it takes and its sign.
        self.expand = expand
        self._memory: np.ndarray | None = None
        self._kernel: StepKernel | None = None
        self._still: np.ndarray | None = None  # the inputs without sensors

    @property
    def n(self) -> int:
        return self.graphs.n

    @property
    def n_outputs(self) -> int:
        return self.graphs.space.n_outputs if self.expand is None else len(self.expand[0])

    def _out(self, x: np.ndarray) -> np.ndarray:
        """Graph outputs (``..., o``) as every actuator's target, followers included."""
        y = scale_outputs(x, self.scaling)
        if self.expand is None:
            return y
        source, sign = self.expand
        return y[..., source] * sign

    @property
    def recurrent(self) -> bool:
        return self.graphs.space.mode == "recurrent"

    def reset(self) -> None:
        self._memory = None

    def _inputs(self, sensors: np.ndarray | None, m: int = 1) -> np.ndarray:
        if self.reads_sensors and sensors is not None:
            return np.asarray(sensors, dtype=np.float64)[:, None, :]
        return np.full((self.n, m, self.n_inputs), DEFAULT_INPUT)

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        # One control step of the whole batch: the step kernel, equal to Graphs.run.
        if self._kernel is None:
            self._kernel = StepKernel(self.graphs)
        memory = None
        if self.recurrent:
            if self._memory is None:
                self._memory = self._kernel.memory()
            memory = self._memory
        if self.reads_sensors and sensors is not None:
            x = np.asarray(sensors, dtype=np.float64)
        else:
            if self._still is None:
                self._still = np.full((self.n, self.n_inputs), DEFAULT_INPUT)
            x = self._still
        return self._out(self._kernel.run(x, t, memory))

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        if self.reads_sensors:
            return None
        times = np.asarray(times, dtype=np.float64)
        if not self.recurrent:  # a function of time only: every step in one run
            return self._out(self.graphs.run(self._inputs(None, len(times)), times))
        self.reset()
        out = np.stack([self(float(t), np.empty((self.n, 0))) for t in times], axis=1)
        self.reset()
        return out

    def take(self, rows: np.ndarray) -> CGPController:
        g = self.graphs
        return CGPController(Graphs(g.space, g.table, g.genomes[np.asarray(rows)]),
                             self.reads_sensors, self.n_inputs, self.scaling, self.expand)


class CGPEncoding(Encoding):
    """CGP genomes as controllers of any environment."""

    Settings = CGPSettings
    export_formats = ("c", "python")

    def __init__(self, settings: CGPSettings, io: ControllerIO) -> None:
        super().__init__(settings, io)
        self.table = settings.table()
        self.reads = bool(settings.sensors) or io.fixed_inputs
        self.n_inputs = io.n_inputs if self.reads else settings.inputs
        if io.fixed_inputs and isinstance(settings.sensors, list):
            # The inputs are the problem's own (a brain's per-joint readings, fitness
            # cases): a graph that read some of them would be another problem. A plain
            # true or false is no choice (a run's written config.toml holds the default).
            raise UserError(f"controller.sensors = {settings.sensors!r}: this graph always "
                            f"reads its fixed inputs ({', '.join(io.inputs)}); leave the "
                            "key out")
        if isinstance(settings.sensors, list) and not io.fixed_inputs and not getattr(
                io, "selected", False):
            raise UserError(f"controller.sensors = {settings.sensors!r}: this environment "
                            "offers no choice of sensors; give true or false")
        if self.reads and io.n_inputs == 0:
            raise ValueError("controller.sensors = true: this environment has no sensors")
        self.coupled = coupling(io, settings.symmetry)
        for f, _, phase in self.coupled:
            if phase not in (0.0, 0.5):
                raise UserError(f"controller.symmetry = {settings.symmetry!r}: output "
                                f"{io.outputs[f]} follows a quarter cycle ({phase:g}); a CGP "
                                "follower takes its leader's target or its reflection")
        followers = {f: (lead, phase) for f, lead, phase in self.coupled}
        #: The outputs the graph computes (the leaders and the free), in output order.
        self.leaders = tuple(k for k in range(io.n_outputs) if k not in followers)
        self.expand = None if not self.coupled else (
            np.array([self.leaders.index(followers[k][0] if k in followers else k)
                      for k in range(io.n_outputs)], dtype=np.int64),
            np.array([-1.0 if k in followers and followers[k][1] == 0.5 else 1.0
                      for k in range(io.n_outputs)]))
        self._space = settings.space(self.n_inputs, len(self.leaders))

    @property
    def space(self) -> CGPSpace:
        return self._space

    def graphs(self, genomes: np.ndarray) -> Graphs:
        return Graphs(self._space, self.table, genomes)

    def controller(self, genomes: np.ndarray, keys: np.ndarray | None = None) -> CGPController:
        return CGPController(self.graphs(genomes), self.reads, self.n_inputs,
                             self.settings.output_scaling, self.expand)

    def input_names(self) -> tuple[str, ...]:
        if self.reads:
            return self.io.inputs
        return tuple(f"in{i}" for i in range(self.n_inputs))

    def output_names(self) -> tuple[str, ...]:
        """The graph's outputs: the actuators it drives itself (followers take theirs)."""
        return tuple(self.io.outputs[k] for k in self.leaders)

    def followers(self) -> dict[str, str]:
        """Each follower's target as a formula of its leader's (``"-FL_hip"``)."""
        return {self.io.outputs[f]: ("-" if phase == 0.5 else "") + self.io.outputs[lead]
                for f, lead, phase in self.coupled}

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        out = describe(self, genome)
        if self.coupled:
            out["symmetry"] = self.settings.symmetry
            out["followers"] = self.followers()
        return out

    def program(self, genome: np.ndarray, note: str = "") -> CGPProgram:
        """One genome's controller as plain data, for report/ to draw and write as code."""
        if self.coupled:  # the code computes the leaders; it says how the rest follow
            rule = ", ".join(f"{f} = {lead}" for f, lead in self.followers().items())
            note = f"{note}; {self.settings.symmetry}: the other joints follow: {rule}"
        return CGPProgram(active_graph(self, genome), self.reads,
                          self.settings.output_scaling, self.space.n_nodes, note)

    def artifacts(self, genome: np.ndarray, note: str = "") -> list[Artifact]:
        """The champion's graph: ``cgp.svg`` and ``cgp.png`` (its diagram),
        ``controller.c`` and ``controller.py`` (the same controller as standalone code)."""
        return [self.program(genome, note)]


@dataclass(frozen=True)
class CGPProgram(Artifact):
    """A CGP controller as plain data: its active graph and what code written from it
    needs (whether it reads its inputs, how outputs are scaled, the node count)."""

    formats: ClassVar[tuple[str, ...]] = ("c", "python")

    graph: ActiveGraph
    #: False: evolved without sensors, every input reads DEFAULT_INPUT.
    reads: bool
    #: ``controller.output_scaling``: "clip" or "tanh".
    scaling: str
    n_nodes: int
    #: Where it came from, for the code's header comment.
    note: str = ""
