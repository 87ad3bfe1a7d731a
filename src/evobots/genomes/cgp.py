"""Cartesian Genetic Programming genomes (seed 002, 2.2 and 3.3.1): integer strings that
encode a graph of function nodes, with the three connection modes and CGP's mutations.

A graph has ``n_inputs`` inputs, ``rows × columns`` nodes and ``n_outputs`` outputs. Sources
are numbered inputs first (``0 .. n_inputs-1``), then nodes in column-major order
(``n_inputs + k`` for node k, whose column is ``k // rows``). Each node is ``1 + arity +
n_params`` genes, ``[function, source_1 .. source_arity, param_1 .. param_n]``, and the
string ends with one source gene per output, so its length is ``r·c·(a + 1 + P) + o``
(seed 002, table 2.1, plus the parameters). Parameters are integers in
``[0, param_levels)`` that the function table maps onto the ranges it needs (a wave's attack
and decay, a constant's value).

Connection modes:

- ``feed-forward``: Miller's CGP. A node in column c reads inputs or nodes of columns
  ``c - levels_back .. c - 1``; outputs read any input or node.
- ``cyclic``: the thesis's mode (3.3.1). Any node may read any input or node, its own
  column, itself and nodes to its right included; the graph is evaluated in two passes over
  the nodes, so a cycle is never followed twice.
- ``recurrent``: Turner & Miller's recurrent CGP. A connection gene is feed-forward (any
  earlier column) except with probability ``recurrent_probability``, when it reads a node in
  its own column or to its right: that value comes from the previous time step, because node
  values persist between steps.

Only active nodes (those the outputs reach) matter. :meth:`CGPSpace.active` finds them for
a whole population at once and :meth:`CGPSpace.phenotype` masks everything else, so an
optimizer can tell that a mutation changed nothing that is expressed. What each gene may
hold and the draws of new values are :mod:`evobots.genomes.cgp_draws`; the walks that find
the active nodes, :mod:`evobots.genomes.cgp_decode`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from . import operators as ops
from .base import GenomeSpace, categorical_diversity
from .cgp_decode import Decoded, Decoder
from .cgp_draws import FUNCTION, OUTPUT, PARAM, SMALL_DRAW, SOURCE, GeneDraws

__all__ = ["FUNCTION", "MODES", "OUTPUT", "PARAM", "SMALL_DRAW", "SMALL_POPULATION", "SOURCE",
           "CGPSpace", "Mode"]

Mode = Literal["feed-forward", "cyclic", "recurrent"]
MODES: tuple[Mode, ...] = ("feed-forward", "cyclic", "recurrent")
#: Populations up to this size measure their diversity by comparing rows pairwise.
SMALL_POPULATION = 16


@dataclass(frozen=True)
class CGPSpace(GenomeSpace):
    """The genomes of one CGP shape. ``arities[f]`` is how many sources function f reads
    (a node of a lower-arity function ignores its extra source genes)."""

    n_inputs: int
    n_outputs: int
    rows: int
    columns: int
    arities: tuple[int, ...]
    #: Columns back a feed-forward node may read; None (or >= columns): all earlier ones.
    levels_back: int | None = None
    mode: Mode = "feed-forward"
    n_params: int = 0
    param_levels: int = 256
    recurrent_probability: float = 0.1
    #: Which functions read their parameters (others' parameter genes are unexpressed).
    uses_params: tuple[bool, ...] = field(default=())

    def __post_init__(self) -> None:
        if min(self.n_inputs, self.n_outputs, self.rows, self.columns) < 1:
            raise ValueError("a CGP needs at least one input, output, row and column")
        if not self.arities or min(self.arities) < 0:
            raise ValueError("a CGP needs a function table with arities >= 0")
        if self.mode not in MODES:
            raise ValueError(f"mode {self.mode!r}: must be one of {', '.join(MODES)}")
        if self.levels_back is not None and self.levels_back < 1:
            raise ValueError("levels_back must be >= 1")
        if self.uses_params and len(self.uses_params) != len(self.arities):
            raise ValueError("uses_params needs one entry per function")

    # ------------------------------------------------------------------ layout
    @property
    def arity(self) -> int:
        return max(max(self.arities), 1)

    @property
    def n_nodes(self) -> int:
        return self.rows * self.columns

    @property
    def node_length(self) -> int:
        return 1 + self.arity + self.n_params

    @property
    def width(self) -> int:
        return self.n_nodes * self.node_length + self.n_outputs

    @property
    def n_functions(self) -> int:
        return len(self.arities)

    def split(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(functions (n, N), sources (n, N, a), params (n, N, P), outputs (n, o))."""
        pop = np.atleast_2d(pop)
        nodes = pop[:, : self.n_nodes * self.node_length].reshape(len(pop), self.n_nodes,
                                                                  self.node_length)
        a = self.arity
        return (nodes[:, :, 0], nodes[:, :, 1 : 1 + a], nodes[:, :, 1 + a :],
                pop[:, self.n_nodes * self.node_length :])

    @cached_property
    def draws(self) -> GeneDraws:
        """Per gene position its kind and choices, and the draws of new values
        (:mod:`evobots.genomes.cgp_draws`)."""
        return GeneDraws(self.n_inputs, self.n_outputs, self.rows, self.columns, self.arity,
                         self.n_params, self.n_functions, self.param_levels, self.mode,
                         self.levels_back, self.recurrent_probability)

    @property
    def _genes(self) -> dict[str, np.ndarray]:
        """Per gene position: its kind and the source ranges it may take."""
        return self.draws.genes

    def gene_kinds(self) -> np.ndarray:
        return self.draws.genes["kind"]

    # ------------------------------------------------------------------ sampling
    def _draw(self, rng: np.random.Generator, pos: np.ndarray,
              current: np.ndarray | None = None) -> np.ndarray:
        """:meth:`GeneDraws.draw`: new values for the genes at ``pos``."""
        return self.draws.draw(rng, pos, current)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        pos = np.tile(np.arange(self.width), n)
        return self.draws.draw(rng, pos).reshape(n, self.width)

    def mutate_rate(self, rng: np.random.Generator, pop: np.ndarray, rate: float,
                    probability: float = 1.0) -> np.ndarray:
        """:meth:`GenomeSpace.mutate_rate` (the same draws) without its masks of padding and
        of eligible rows where they are all True: CGP genomes have no padding, and with
        ``probability`` 1 every row is eligible (and no row draw is made)."""
        if rate <= 0 or len(pop) == 0:
            return pop
        mask = ops.sparse_mask(rng, pop.shape, rate)
        if probability < 1:
            mask &= ops.row_mask(rng, len(pop), probability)[:, None]
        return self.mutate(rng, pop, mask)

    def family(self, rng: np.random.Generator, parent: np.ndarray, n: int, rate: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """The ``parent`` (row 0) and ``n`` children of it by :meth:`mutate_rate` (rows 1..n),
        and which children have its phenotype (:meth:`same_phenotype`): the same draws and
        answers, but the children are compared with the parent at the mutated positions
        only (nowhere else can they differ)."""
        w = self.width
        pop = np.repeat(parent[None], n + 1, axis=0)
        kids = pop.reshape(-1)[w:]  # the children's genes, flat
        at = ops.sparse_positions(rng, n * w, rate) if n else np.zeros(0, dtype=np.int64)
        same = [True] * n
        entry = self._entry(parent)
        if self.mode != "recurrent" and 0 < len(at) <= SMALL_DRAW:
            # A few genes: lists all the way (the draws of GeneDraws._draw_few).
            flat = at.tolist()
            where = at % w
            pos, cur = where.tolist(), parent[where].tolist()
            new_list = self.draws.draw_list(rng, pos, cur)
            kids[at] = new_list
            expressed = self._expressed_list(parent, entry)
            kind, arity_of = self.draws.kind_list, self.decoder.arity_of
            # A child whose expressed changes are all functions of the same arity (and use
            # of parameters) has the parent's graph: its active nodes and levels.
            rewired = [False] * n
            for a, p, c, v in zip(flat, pos, cur, new_list, strict=True):
                if v != c and expressed[p]:
                    i = a // w
                    same[i] = False
                    if kind[p] != FUNCTION or arity_of(c, 0) != arity_of(v, 0) or (
                            self.n_params and self._uses_of(c) != self._uses_of(v)):
                        rewired[i] = True
            for i in range(n):
                if not (same[i] or rewired[i]):
                    self.decoder.remember(entry.same_graph(), pop[1 + i])
        elif len(at):
            pos_a = at % w
            cur_a = parent[pos_a]
            new = self.draws.draw(rng, pos_a, cur_a)
            kids[at] = new
            changed = (new != cur_a) & self._expressed_of(parent, entry)[pos_a]
            for i in (at[changed] // w).tolist():
                same[i] = False
        # Of the kids with the parent's phenotype only the last can replace it (they all
        # have its fitness, and an ES's ties go to the last): that one is remembered.
        for i in range(n - 1, -1, -1):
            if same[i]:
                self.decoder.remember(entry, pop[1 + i])
                break
        return pop, np.array(same, dtype=bool)


    def _uses_of(self, f: int) -> bool:
        """Whether function gene ``f`` reads its parameters (False out of range)."""
        return 0 <= f < self.n_functions and bool(self._tables["uses"][f])

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        out = np.array(pop, order="C")  # a fresh copy, flat-indexable
        at = np.flatnonzero(mask)  # row by row, as np.nonzero(mask)
        if at.size:
            flat = out.reshape(-1)
            flat[at] = self.draws.draw(rng, at % self.width, flat[at])
        return out

    def mutate_active(self, rng: np.random.Generator, pop: np.ndarray,
                      max_tries: int = 10_000) -> np.ndarray:
        """Goldman & Punch's single-active mutation: mutate random genes of each genome,
        one at a time, until one that is expressed has changed."""
        out = pop.copy()
        todo = np.arange(len(pop))
        for _ in range(max_tries):
            if not todo.size:
                break
            expressed = self.expressed(out[todo])
            cols = (rng.random(len(todo)) * self.width).astype(np.int64)
            hit = expressed[np.arange(len(todo)), cols]
            out[todo, cols] = self.draws.draw(rng, cols, out[todo, cols])
            todo = todo[~hit]
        return out

    # ------------------------------------------------------------------ activity
    def active(self, pop: np.ndarray) -> np.ndarray:
        """(n, N) mask of the nodes the outputs reach, through any path (cycles included).

        Found per genome by a walk back from the outputs, and remembered: an optimizer asks
        about the same parent again and again, and the kernel about the children it just
        compared (a few thousand recent genomes are kept)."""
        pop = np.atleast_2d(pop)
        out = np.empty((len(pop), self.n_nodes), dtype=bool)
        for i, row in enumerate(pop):
            out[i] = self._entry(row).active(self.n_nodes)
        return out

    def stages(self, pop: np.ndarray) -> np.ndarray:
        """Every active node of the batch, (3, k): its row, its stage and its node, in row
        order and each row's nodes in slot order. A node's stage is when a kernel may
        compute it: a feed-forward node's level (:meth:`levels`), any other mode's node
        its slot."""
        pop = np.atleast_2d(pop)
        rows: list[int] = []
        stages: list[int] = []
        nodes: list[int] = []
        for i, row in enumerate(pop):
            e = self._entry(row)
            rows += [i] * len(e.nodes)
            stages += e.stages
            nodes += e.nodes
        return np.array([rows, stages, nodes], dtype=np.int64).reshape(3, len(rows))

    def _entry(self, row: np.ndarray) -> Decoded:
        """A genome's remembered :class:`Decoded` (see :mod:`evobots.genomes.cgp_decode`)."""
        return self.decoder.entry(row)

    @cached_property
    def decoder(self) -> Decoder:
        """Finds and remembers genomes' active nodes: the fast walks and the cache of recent
        genomes live there, behind one seam, not in this space."""
        return Decoder(self.n_inputs, self.n_outputs, self.rows * self.columns,
                       self.node_length, self.arities, self.mode == "feed-forward")

    def levels(self, pop: np.ndarray) -> np.ndarray:
        """(n, N) feed-forward depth of each active node (1 + the deepest node it reads,
        inputs at 0; -1 for inactive nodes): nodes of one level never read each other, so
        a kernel may compute a whole level at once. Feed-forward genomes only; one whose
        node reads a node at or after itself (not made by this space) gets ``slot + 1``,
        the slot order."""
        if self.mode != "feed-forward":
            raise ValueError("levels: only feed-forward graphs have them")
        pop = np.atleast_2d(pop)
        out = np.empty((len(pop), self.n_nodes), dtype=np.int64)
        for i, row in enumerate(pop):
            out[i] = self._entry(row).levels(self.n_nodes)
        return out

    def expressed(self, pop: np.ndarray) -> np.ndarray:
        """(n, width) mask of the genes that shape the graph's outputs: each active node's
        function gene, the source genes its function reads and its parameters if the
        function uses them, and every output gene (remembered with the active nodes)."""
        pop = np.atleast_2d(pop)
        out = np.empty((len(pop), self.width), dtype=bool)
        for i, row in enumerate(pop):
            out[i] = self._expressed_row(row)
        return out

    def _expressed_row(self, row: np.ndarray) -> np.ndarray:
        """One genome's remembered expressed genes (not a copy: read only)."""
        return self._expressed_of(row, self._entry(row))

    def _expressed_list(self, row: np.ndarray, entry: Decoded) -> list[bool]:
        """:meth:`_expressed_of` as a list (remembered too)."""
        if entry.expressed_list is None:
            entry.expressed_list = self._expressed_of(row, entry).tolist()
        return entry.expressed_list

    def _expressed_of(self, row: np.ndarray, entry: Decoded) -> np.ndarray:
        mask = entry.expressed
        if mask is None:
            mask = entry.expressed = self._expressed(row, np.array(entry.nodes,
                                                                   dtype=np.int64))
        return mask

    def _expressed(self, genome: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        nl, a = self.node_length, self.arity
        base = nodes * nl
        f = np.clip(genome[base], 0, self.n_functions - 1)
        mask = np.zeros(self.width, dtype=bool)
        mask[base] = True
        offset = np.arange(1, 1 + a)
        reads = offset[None, :] <= self._tables["arity"][f][:, None]
        mask[(base[:, None] + offset[None, :])[reads]] = True
        if self.n_params:
            uses = self._tables["uses"][f]
            mask[(base[uses][:, None] + np.arange(1 + a, nl)[None, :]).ravel()] = True
        mask[self.n_nodes * nl :] = True
        return mask

    @cached_property
    def _tables(self) -> dict[str, np.ndarray]:
        """Per function: how many sources it reads, whether it reads its parameters."""
        uses = self.uses_params or (True,) * self.n_functions
        return {"arity": np.asarray(self.arities, dtype=np.int64),
                "uses": np.asarray(uses, dtype=bool)}

    def phenotype(self, pop: np.ndarray) -> np.ndarray:
        """The genomes with every unexpressed gene set to -1: equal rows compute the same."""
        pop = np.atleast_2d(pop)
        return np.where(self.expressed(pop), pop, -1)

    def same_phenotype(self, parent: np.ndarray, kids: np.ndarray) -> np.ndarray:
        """Which of ``kids`` have the ``parent``'s phenotype: exactly those that differ from
        it only in genes the parent does not express (its outputs, active functions and
        their sources are then unchanged, so the walk finds the same graph), found without
        walking the kids. Such a kid also has the parent's active nodes, expressed genes and
        levels, so it is remembered with the parent's (an ES often adopts one)."""
        kids = np.atleast_2d(kids)
        same = ~((kids != parent) & self._expressed_row(parent)).any(axis=1)
        if same.any():
            self._remember(parent, kids[same])
        return same

    def _remember(self, parent: np.ndarray, kids: np.ndarray) -> None:
        """Remember ``kids``, which have the ``parent``'s phenotype, with its entry."""
        entry = self._entry(parent)
        for kid in kids:
            self.decoder.remember(entry, kid)

    def diversity(self, pop: np.ndarray) -> float:
        """:func:`categorical_diversity`, to the last bit. A (1+λ)-ES population is a few
        genomes that differ in a few positions, so their mode counts come from comparing
        every pair of rows (n² cheap comparisons) at just those positions (elsewhere all n
        agree) instead of a count table over every gene value."""
        n = len(pop)
        if n < 2 or n > SMALL_POPULATION:
            return categorical_diversity(pop)
        # (Ufuncs' reduce, not the array methods: the same sums, less overhead.)
        cols = np.logical_or.reduce(pop != pop[0], axis=0).nonzero()[0]
        if not len(cols):
            return 0.0
        # Per such position, how often its most common value occurs; then the same float
        # arithmetic as categorical_diversity (every position holds n genes), a position
        # where all agree giving 1 - n / n = 0, and the mean as ndarray.mean sums it.
        sub = pop[:, cols]
        mode = np.maximum.reduce(np.add.reduce(sub[:, None, :] == sub[None, :, :], axis=1),
                                 axis=0)
        frac = np.zeros(pop.shape[1])
        frac[cols] = 1.0 - mode / n
        return float(np.add.reduce(frac) / pop.shape[1])

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Position-wise crossover with cut points between whole nodes (and outputs): a
        node is never half one parent's and half the other's."""
        nl, nn = self.node_length, self.n_nodes
        mask = ops.crossover_mask(rng, len(a), nn + self.n_outputs, kind)
        mask[~(rng.random(len(a)) < rate)] = True
        genes = np.concatenate([np.repeat(mask[:, :nn], nl, axis=1), mask[:, nn:]], axis=1)
        return np.where(genes, a, b), np.where(genes, b, a)
