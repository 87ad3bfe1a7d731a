"""The CGP batch kernel: a whole population's graphs evaluated at once, node slot by node slot.

:class:`Graphs` decodes a batch of CGP genomes once: which nodes are active, and for every
node slot the individuals that compute each function there. Running it is then one gather
and one numpy call per (slot, function) pair, for all individuals and all their cases at
once; inactive slots are skipped and no Python function is compiled per individual. A
"case" is a parity row or a regression point for the literature's benchmarks, and one
robot's control step for a controller: the same kernel serves both. :class:`StepKernel` is
the same run for one case per graph, in fewer numpy calls.

- ``feed-forward`` graphs run their active slots once, in order;
- ``cyclic`` graphs (seed 002, 3.3.1) run them twice: nodes start at 0, the first pass
  gives every node a value, the second recomputes them with those, and no cycle is followed
  more than twice;
- ``recurrent`` graphs run once per time step and keep every node's value to the next, so
  a connection to a node at or after itself reads the previous step's value;
  :meth:`evobots.controllers.cgp.CGPController.reset` forgets them.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import numpy as np

from ..genomes.cgp import CGPSpace
from .cgp_functions import Fn, Function

#: Node values are kept within this magnitude, so no product or sum overflows to inf/NaN.
BIG = 1e12


@lru_cache(maxsize=64)
def _lookup_template(n: int, ni: int, nn: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``n`` graphs: the value row of every graph's inputs in a flat (graph, source)
    table (nodes at 0 until a batch fills in its active ones), and each graph's first
    entry in it, (n, 1)."""
    w = ni + nn
    where = np.zeros((n, w), dtype=np.int64)
    where[:, :ni] = np.arange(n * ni).reshape(n, ni)
    bases = np.arange(0, n * w, w)[:, None]
    where.flags.writeable = bases.flags.writeable = False  # shared: copied to be filled
    return where.reshape(-1), bases


def node_params(space: CGPSpace, table: tuple[Function, ...], genomes: np.ndarray,
                active: np.ndarray) -> np.ndarray | None:
    """Every node's parameters as its function reads them, ``(n, N, P)`` in [0, 1] (None
    without parameters): the genes, except that a node whose function ``shares`` another's
    takes those of its graph's first active node of that function, when there is one
    (``wave2-shared``, seed 002 4.6.1)."""
    if not space.n_params:
        return None
    fn, _, par, _ = space.split(genomes)
    p = par.astype(np.float64) / max(space.param_levels - 1, 1)
    names = [f.name for f in table]
    for i, f in enumerate(table):
        if f.shares is None or f.shares not in names:
            continue
        source = active & (fn == names.index(f.shares))
        has = source.any(axis=1)
        r, c = np.nonzero((fn == i) & has[:, None])
        p[r, c] = p[r, source.argmax(axis=1)[r]]
    return p


def _lookup(n: int, ni: int, nn: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_lookup_template`'s table, a copy to fill in, and its row bases."""
    where, bases = _lookup_template(n, ni, nn)
    return where.copy(), bases


#: A (stage, function) group of a plan: the function, its rows of the value buffer (first,
#: end), the same within its stage's block, how many sources it reads, its params.
Group = tuple[Fn, int, int, int, int, int, np.ndarray]


class Graphs:
    """A decoded batch of ``n`` CGP graphs of one :class:`CGPSpace`."""

    def __init__(self, space: CGPSpace, table: tuple[Function, ...],
                 genomes: np.ndarray) -> None:
        genomes = np.atleast_2d(np.asarray(genomes, dtype=np.int64))
        if genomes.shape[1] != space.width:
            raise ValueError(f"CGP genomes have {space.width} genes, got {genomes.shape[1]}")
        if len(table) != space.n_functions:
            raise ValueError("the function table does not match the genome space")
        self.space, self.table, self.genomes = space, table, genomes
        n = self.n = len(genomes)
        ni, nn, nl, a = space.n_inputs, space.n_nodes, space.node_length, space.arity
        self.outputs = genomes[:, nn * nl :]
        self.passes = 2 if space.mode == "cyclic" else 1
        # The run computes the active nodes stage by stage, one numpy call per (stage,
        # function) for every individual and case at once. A cyclic or recurrent graph's
        # stages are its node slots in order (their values depend on that order); a
        # feed-forward node depends only on nodes of lower levels, so its stage is its
        # level and one call computes a level's nodes in all slots: the same values.
        rsn = space.stages(genomes)  # rows, stages, nodes
        genes = genomes[:, : nn * nl].reshape(n, nn, nl)[rsn[0], rsn[2]]
        order = np.lexsort((rsn[0], genes[:, 0], rsn[1]))
        rows, stage, nodes = rsn[:, order]
        genes = genes[order]
        k = len(rows)
        # The value buffer is flat, one row per value and a column per case: every graph's
        # inputs first (graph i's input j at row i * ni + j), then the active nodes of all
        # graphs in the order they are computed, so each (stage, function) group writes
        # one contiguous block and each stage is clipped as one block. Inactive nodes are
        # never computed nor read (the nodes an active node or an output reads are
        # active).
        self.size = n * ni + k
        off = n * ni
        # Graph i's source s (input or node) is value row where[i * (ni + nn) + s].
        w = ni + nn
        where, bases = _lookup(n, ni, nn)
        base = rows * w
        where[base + (nodes + ni)] = np.arange(off, off + k)
        # (Genes out of range, which this space never makes, read the last node.)
        self._outputs = where.take(bases + np.minimum(self.outputs, w - 1))
        reads = where.take(base + np.minimum(genes[:, 1 : 1 + a].T, w - 1))
        #: (n, N, P) parameters when a function takes another node's (else None: each
        #: node's own genes, read below).
        self.node_params = (node_params(space, table, genomes, self.active)
                            if any(f.shares for f in table) else None)
        # Without parameters every group gets the same empty ones (no function reads them).
        params = ((genes[:, 1 + a :].astype(np.float64) / max(space.param_levels - 1, 1)
                   )[:, None, :] if space.n_params else None)
        if self.node_params is not None:
            params = self.node_params[rows, nodes][:, None, :]
        no_params = np.zeros((0, 1, 0))
        # Groups and stages end where the function or the stage changes (a few hundred
        # nodes at most: quicker as lists than in numpy's calls).
        funs, stages = genes[:, 0].tolist(), stage.tolist()
        q = min(a, 2)  # a node function reads at most two sources (a and b)
        #: Per stage: its block of value rows, the rows its nodes read (q, block) or None
        #: when none reads any, and its groups: (function, first and end row of the block
        #: it writes, the same within the stage's block, sources read (0 to 2), params
        #: (g, 1, P)).
        self.plan: list[tuple[int, int, np.ndarray | None, list[Group]]] = []
        groups: list[Group] = []
        first = lo = 0
        reading = False
        for hi in range(1, k + 1):
            if hi < k and funs[hi] == funs[lo] and stages[hi] == stages[lo]:
                continue
            fun = table[funs[lo]]
            arity = min(fun.arity, 2)
            reading = reading or arity > 0
            groups.append((fun.fn, off + lo, off + hi, lo - first, hi - first, arity,
                           no_params if params is None else params[lo:hi]))
            if hi == k or stages[hi] != stages[lo]:
                self.plan.append((off + first, off + hi,
                                  reads[:q, first:hi] if reading else None, groups))
                groups, first, reading = [], hi, False
            lo = hi

    @cached_property
    def active(self) -> np.ndarray:
        """(n, N) mask of each graph's active nodes."""
        return self.space.active(self.genomes)

    def values(self, m: int) -> np.ndarray:
        """A fresh value buffer for ``m`` cases: every graph's inputs and active nodes
        (``(values, m)``), nodes at 0."""
        return np.zeros((self.size, m))

    def run(self, inputs: np.ndarray, t: np.ndarray | float = 0.0,
            values: np.ndarray | None = None) -> np.ndarray:
        """Outputs ``(n, m, n_outputs)`` for ``inputs`` ``(n, m, n_inputs)`` (or ``(m,
        n_inputs)``, shared by all graphs) at times ``t`` (scalar or ``(m,)``).

        ``values`` (from :meth:`values`) carries node values between calls: a recurrent
        graph's memory. Without it every call starts from zero.
        """
        x = np.asarray(inputs, dtype=np.float64)
        n, ni = self.n, self.space.n_inputs
        m = x.shape[-2]
        v = self.values(m) if values is None else values
        work = v if v.flags.c_contiguous else np.ascontiguousarray(v)
        # Graph i's input j is row i * ni + j.
        work[: n * ni].reshape(n, ni, m)[...] = x.swapaxes(-1, -2)
        tt = np.empty((1, m))
        tt[0] = t  # a scalar or one time per case
        with np.errstate(all="ignore"):
            if self.passes == 1 and values is None and self.size > n * ni:
                # One pass from zero writes every node once, so if no value strays beyond
                # BIG, clipping each stage would have changed nothing: the run skips it,
                # and only a run where one did stray is made again with the clips.
                self._pass(work, tt, m, clip=False)
                nodes = work[n * ni :]
                if not np.maximum.reduce(np.abs(nodes), axis=None) <= BIG:  # (NaN too)
                    nodes[...] = 0.0
                    self._pass(work, tt, m, clip=True)
            else:
                for _ in range(self.passes):
                    self._pass(work, tt, m, clip=True)
        if work is not v:
            v[...] = work
        return work[self._outputs].swapaxes(1, 2)

    def _pass(self, work: np.ndarray, tt: np.ndarray, m: int, clip: bool) -> None:
        """One pass over the plan: per stage one gather of every source its nodes read
        (all computed before it), then each group's function on its part of them; the
        stage clipped once it is done (no node of a stage reads another) when ``clip``."""
        for first, end, src, groups in self.plan:
            ab = None if src is None else work.take(src, axis=0)
            for fn, lo, hi, glo, ghi, arity, p in groups:
                if not arity or ab is None:
                    a = b = np.zeros((hi - lo, m))
                else:
                    a = ab[0, glo:ghi]
                    b = ab[1, glo:ghi] if arity > 1 else a
                work[lo:hi] = fn(a, b, p, tt)
            if clip:
                block = work[first:end]
                np.minimum(block, BIG, out=block)
                np.maximum(block, -BIG, out=block)


class StepKernel:
    """:meth:`Graphs.run` for one case per graph (a controller's control step), bit for bit,
    in a fraction of the numpy calls.

    With one case per graph the cost is numpy's overhead per call, not arithmetic. So the
    values lie flat (value ``k`` of graph ``i`` at ``k * n + i``), a (slot, function) group
    is one gather per source, the function and one scatter, and each slot is clipped once.
    Nodes that read no node (wave, const) depend on the time alone: they are computed once
    per call for all slots together, written at their slot's turn in the first pass (earlier
    readers still see 0) and left as they are in the second.
    """

    def __init__(self, graphs: Graphs) -> None:
        space, n = graphs.space, graphs.n
        ni = space.n_inputs
        self.n, self.n_inputs, self.passes = n, ni, graphs.passes
        self.size = n * (ni + space.n_nodes)
        fn, src, par, _ = space.split(graphs.genomes)
        params = (par.astype(np.float64) / max(space.param_levels - 1, 1)
                  if graphs.node_params is None else graphs.node_params)
        self.outputs = graphs.outputs * n + np.arange(n)[:, None]
        fixed: dict[Function, list[tuple[np.ndarray, np.ndarray]]] = {}
        slots = []
        for j in np.flatnonzero(graphs.active.any(axis=0)):
            here = graphs.active[:, j]
            value = ni + int(j)
            dynamic, fixed_here = [], []
            for f in np.unique(fn[here, j]):
                rows = np.flatnonzero(here & (fn[:, j] == f))
                fun = graphs.table[int(f)]
                at = value * n + rows
                if fun.arity == 0:
                    fixed.setdefault(fun, []).append((params[rows, j], at))
                    fixed_here.append(at)
                    continue
                b = src[rows, j, 1] * n + rows if fun.arity > 1 else None
                dynamic.append((fun.fn, at, src[rows, j, 0] * n + rows, b, params[rows, j]))
            slots.append((slice(value * n, (value + 1) * n), dynamic, fixed_here))
        #: Per function that reads no node: (fn, its nodes' params, their positions).
        self.fixed = [(fun.fn, np.concatenate([p for p, _ in parts]),
                       np.concatenate([at for _, at in parts])) for fun, parts in fixed.items()]
        index = {int(at): k for k, at in enumerate(
            np.concatenate([at for *_, at in self.fixed]) if self.fixed else [])}
        #: Per active slot: its values, its groups (fn, positions, sources a and b, params),
        #: the positions of its fixed nodes and where their values are in the call's.
        self.slots = [(seg, dynamic,
                       np.concatenate(here) if here else None,
                       np.array([index[int(a)] for a in np.concatenate(here)]) if here else None)
                      for seg, dynamic, here in slots]
        self._values = np.zeros(self.size)

    def memory(self) -> np.ndarray:
        """A flat value buffer with every node at 0 (a recurrent graph's memory)."""
        return np.zeros(self.size)

    def run(self, inputs: np.ndarray, t: float, memory: np.ndarray | None = None
            ) -> np.ndarray:
        """Outputs ``(n, n_outputs)`` for ``inputs (n, n_inputs)`` at time ``t``; as
        ``Graphs.run(inputs[:, None], t, values)[:, 0]``, ``memory`` (from :meth:`memory`)
        in the place of ``values``."""
        n, ni = self.n, self.n_inputs
        v = memory
        if v is None:
            v = self._values
            v[ni * n :] = 0.0
        v[: ni * n].reshape(ni, n)[...] = np.asarray(inputs, dtype=np.float64).T
        tt = np.asarray(t, dtype=np.float64)
        with np.errstate(all="ignore"):
            fixed = (np.concatenate([np.clip(fun(np.zeros(len(at)), np.zeros(len(at)), p, tt),
                                             -BIG, BIG) for fun, p, at in self.fixed])
                     if self.fixed else None)
            for pass_ in range(self.passes):
                for seg, dynamic, at, take in self.slots:
                    if at is not None and pass_ == 0:
                        assert fixed is not None
                        v[at] = fixed[take]
                    if not dynamic:
                        continue
                    for fun, out, a, b, p in dynamic:
                        va = v[a]
                        v[out] = fun(va, va if b is None else v[b], p, tt)
                    s = v[seg]
                    np.minimum(s, BIG, out=s)
                    np.maximum(s, -BIG, out=s)
        return v[self.outputs]
