"""One CGP genome's active graph as plain data: for best.json, diagrams and code export.

Only active nodes appear. Each node names its function, its sources (``in3``, ``n12``) and
its parameters (already mapped: a wave's attack and decay in seconds, a constant's value);
each output names its source. Edges are classed as ``forward`` (from an input or an earlier
node), ``cycle`` (cyclic mode: to the node itself or a later one, evaluated in the second
pass) or ``recurrent`` (recurrent mode: the previous time step's value).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..genomes.cgp import CGPSpace
from .base import ControllerIO
from .cgp_functions import CONST_INTEGERS, FUNCTIONS, WAVE_SECONDS, Function
from .cgp_kernel import node_params


class GraphEncoding(Protocol):
    """What the graph view reads of a CGP encoding (``cgp.CGPEncoding``), named here so
    that this module need not import the encoding, which imports it."""

    @property
    def space(self) -> CGPSpace: ...
    @property
    def table(self) -> tuple[Function, ...]: ...
    @property
    def io(self) -> ControllerIO: ...
    def input_names(self) -> tuple[str, ...]: ...
    def output_names(self) -> tuple[str, ...]: ...


@dataclass(frozen=True)
class Node:
    index: int
    function: str
    sources: tuple[int, ...]
    #: The parameters as the function reads them, in [0, 1].
    params: tuple[float, ...]


@dataclass(frozen=True)
class ActiveGraph:
    """The expressed part of one genome; sources number inputs first, then nodes."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    nodes: tuple[Node, ...]
    output_sources: tuple[int, ...]
    mode: str
    rows: int

    def source_name(self, s: int) -> str:
        ni = len(self.inputs)
        return self.inputs[s] if s < ni else f"n{s - ni}"

    def edge_kind(self, source: int, node: int) -> str:
        """How ``node`` reads ``source``: forward, cycle or recurrent."""
        ni = len(self.inputs)
        if source < ni or source - ni < node:
            # Same-column reads run in the node order too, so they are forward.
            return "forward"
        return "recurrent" if self.mode == "recurrent" else "cycle"


def active_graph(encoding: GraphEncoding, genome: np.ndarray) -> ActiveGraph:
    space = encoding.space
    g = np.asarray(genome, dtype=np.int64)[None]
    fn, src, _, outs = space.split(g)
    act = space.active(g)[0]
    # The parameters as the kernel reads them (a wave2-shared node's are its first wave's).
    par = node_params(space, encoding.table, g, act[None])
    nodes = []
    for k in np.flatnonzero(act):
        fun = encoding.table[int(fn[0, k])]
        nodes.append(Node(int(k), fun.name, tuple(int(s) for s in src[0, k, : fun.arity]),
                          tuple(float(p) for p in par[0, k])
                          if fun.params and par is not None else ()))
    return ActiveGraph(encoding.input_names(), encoding.output_names(), tuple(nodes),
                       tuple(int(o) for o in outs[0]), space.mode, space.rows)


def param_text(node: Node) -> str:
    """Parameters as people read them: a wave's attack/decay in s, a constant's value."""
    if not node.params:
        return ""
    if node.function.startswith("wave"):
        lo, hi = WAVE_SECONDS
        a, d = (lo + (hi - lo) * p for p in node.params[:2])
        return f"attack {a:.2f} s, decay {d:.2f} s"
    if node.function == "const":
        return f"{2.0 * node.params[0] - 1.0:.3f}"
    if node.function == "const-int":
        value = FUNCTIONS["const-int"].fn(np.zeros(1), np.zeros(1),
                                          np.array([node.params]), np.zeros(1))
        return f"{int(value[0]):d} (of {CONST_INTEGERS[0]}..{CONST_INTEGERS[1]})"
    return ", ".join(f"{p:.3f}" for p in node.params)


def describe(encoding: GraphEncoding, genome: np.ndarray) -> dict[str, Any]:
    """The active graph for best.json: nodes with their functions and sources, outputs."""
    graph = active_graph(encoding, genome)
    nodes = {}
    for n in graph.nodes:
        entry: dict[str, Any] = {"function": n.function,
                                 "sources": [graph.source_name(s) for s in n.sources]}
        if n.params:
            entry["params"] = param_text(n)
        nodes[f"n{n.index}"] = entry
    return {
        "mode": graph.mode,
        "active_nodes": len(graph.nodes),
        "nodes": nodes,
        "outputs": {name: graph.source_name(s)
                    for name, s in zip(graph.outputs, graph.output_sources, strict=True)},
    }
