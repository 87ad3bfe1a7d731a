"""How a CGP genome's active nodes and their stages are found: a readable reference walk, the
fast walks checked against it, and the cache of recent genomes, behind one seam.

:class:`Decoder` is that seam. :meth:`Decoder.reference` is the plain walk back from the
outputs (a stack of nodes to visit) followed, for a feed-forward graph, by one pass that
gives each active node its level. :meth:`Decoder.walk` is what every caller uses: for
feed-forward genomes it tries :meth:`Decoder.walk_binary` (every function reads two
sources) and :meth:`Decoder.walk_feed_forward`, which find the same nodes and levels
several times faster by keeping the nodes to visit as the bits of one integer; with
``fast=False`` it is the reference. ``tests/test_cgp_equivalence.py`` checks the two agree
on every mode and shape. :meth:`Decoder.entry` remembers a few thousand recent genomes'
results (an ES asks about its parent again and again, and the kernel about the children it
has just compared), most recently used last.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

#: Genomes whose active nodes a decoder remembers.
ACTIVE_CACHE = 4096


class Decoded:
    """What a space remembers of one genome: its active nodes in slot order and their
    stages (see :meth:`~evobots.genomes.cgp.CGPSpace.stages`), as lists (a kernel joins
    many genomes' lists before it makes one array of them), its expressed genes once asked
    for, and the masks made from them."""

    __slots__ = ("_active", "_levels", "expressed", "expressed_list", "nodes", "stages")

    def __init__(self, nodes: list[int], stages: list[int]) -> None:
        self.nodes, self.stages = nodes, stages
        self.expressed: np.ndarray | None = None
        self.expressed_list: list[bool] | None = None
        self._active: np.ndarray | None = None
        self._levels: np.ndarray | None = None

    def same_graph(self) -> Decoded:
        """The entry of a genome with these active nodes and stages whose functions may
        differ (so may its expressed parameters: found anew when asked for)."""
        return Decoded(self.nodes, self.stages)

    def active(self, n_nodes: int) -> np.ndarray:
        """The (N,) mask of active nodes (read only)."""
        if self._active is None:
            self._active = np.zeros(n_nodes, dtype=bool)
            self._active[self.nodes] = True
        return self._active

    def levels(self, n_nodes: int) -> np.ndarray:
        """A feed-forward genome's (N,) levels, -1 where inactive (read only)."""
        if self._levels is None:
            self._levels = np.full(n_nodes, -1, dtype=np.int64)
            self._levels[self.nodes] = self.stages
        return self._levels


class Decoder:
    """Finds each genome's :class:`Decoded` for one CGP shape (``n_inputs`` inputs,
    ``n_nodes`` nodes of ``node_length`` genes, the function table's ``arities``) and
    remembers recent ones. ``fast=False``: every walk is :meth:`reference`."""

    def __init__(self, n_inputs: int, n_outputs: int, n_nodes: int, node_length: int,
                 arities: tuple[int, ...], feed_forward: bool, fast: bool = True) -> None:
        self.ni, self.no, self.nn, self.nl = n_inputs, n_outputs, n_nodes, node_length
        self.arities = arities
        self.feed_forward = feed_forward
        self.fast = fast
        #: Whether every function reads two sources.
        self.binary = set(arities) == {2}
        #: A function gene's arity (``get(f, 0)``: 0 for a gene out of range).
        self.arity_of = dict(enumerate(arities)).get
        # An OrderedDict, not a dict: a dict whose oldest keys keep going finds its first
        # key ever more slowly (past the holes they leave).
        self.cache: OrderedDict[bytes, Decoded] = OrderedDict()

    # ------------------------------------------------------------------ the cache
    def entry(self, row: np.ndarray) -> Decoded:
        """A genome's remembered :class:`Decoded` (the most recently used kept)."""
        cache = self.cache
        key = row.tobytes()
        entry = cache.get(key)
        if entry is None:
            if len(cache) >= ACTIVE_CACHE:
                cache.popitem(last=False)
            entry = cache[key] = self.walk(row)
        else:
            cache.move_to_end(key)  # the most recently used last: the oldest go first
        return entry

    def remember(self, entry: Decoded, genome: np.ndarray) -> None:
        """Remember ``genome`` as having ``entry``'s nodes (it computes what they compute)."""
        cache = self.cache
        key = genome.tobytes()
        if key not in cache:
            if len(cache) >= ACTIVE_CACHE:
                cache.popitem(last=False)
            cache[key] = entry

    # ------------------------------------------------------------------ the walks
    def walk(self, genome: np.ndarray) -> Decoded:
        """One genome's active nodes and their stages: a fast walk where one applies, else
        the reference."""
        if self.fast and self.feed_forward:
            g = np.ascontiguousarray(genome).data  # a memoryview: ints on indexing, no copy
            todo = self._output_nodes(g)
            if todo is not None:  # (else an output reads beyond the graph)
                swept = self.walk_binary(g, todo) if self.binary else None
                if swept is None:
                    swept = self.walk_feed_forward(g, todo)
                if swept is not None:
                    return swept
        return self.reference(genome)

    def reference(self, genome: np.ndarray) -> Decoded:
        """The plain walk back from the outputs, through any path (cycles included), and
        then the stages: a feed-forward node's level (1 + the deepest source it reads,
        inputs at 0), any other mode's node its slot. A "feed-forward" genome whose node
        reads a node at or after itself (not made by a feed-forward space) runs in slot
        order: its stages are slot + 1."""
        ni, nl, nn = self.ni, self.nl, self.nn
        g = [int(x) for x in np.asarray(genome).tolist()]
        active = [False] * nn
        stack = [s - ni for s in g[nn * nl:] if s >= ni]
        while stack:
            k = stack.pop()
            if active[k]:
                continue
            active[k] = True
            for s in self._reads(g, k):
                if s >= ni and not active[s - ni]:
                    stack.append(s - ni)
        found = [k for k in range(nn) if active[k]]
        if not self.feed_forward:
            return Decoded(found, found)
        level = [0] * nn
        for k in found:
            reads = [s - ni for s in self._reads(g, k) if s >= ni]
            if any(s >= k for s in reads):
                return Decoded(found, [k + 1 for k in found])
            level[k] = 1 + max((level[s] for s in reads), default=0)
        return Decoded(found, [level[k] for k in found])

    def _reads(self, g: list[int], k: int) -> list[int]:
        """The source genes node ``k``'s function reads (none for a function gene out of
        range)."""
        base = k * self.nl
        return g[base + 1: base + 1 + self.arity_of(g[base], 0)]

    def _output_nodes(self, g: memoryview) -> int | None:
        """The nodes the outputs of genes ``g`` read, as the bits of one integer (the fast
        walks' first nodes to visit); None when an output reads beyond the graph."""
        ni, nn = self.ni, self.nn
        todo = 0
        for s in g[nn * self.nl :]:
            if s >= ni:
                if s - ni >= nn:
                    return None
                todo |= 1 << (s - ni)
        return todo

    def walk_feed_forward(self, g: memoryview, todo: int) -> Decoded | None:
        """:meth:`reference` of a feed-forward genome (its genes ``g``, read one by one: the
        few it needs, not a list of all), from the nodes its outputs read (``todo``,
        :meth:`_output_nodes`). The nodes still to visit are the bits of one integer and
        the highest goes first, so a node comes after every node that reads it and each is
        visited once; the levels then follow in one pass back up. None when a node reads
        one at or after itself: the general walk handles those."""
        ni, nl, nn = self.ni, self.nl, self.nn
        arity_of = self.arity_of
        found = []
        # Sources are read one by one, not looped over: functions read at most two.
        while todo:
            k = todo.bit_length() - 1
            todo ^= 1 << k
            found.append(k)
            base = k * nl
            ar = arity_of(g[base], 0)
            if ar:
                s = g[base + 1] - ni
                if s >= 0:
                    if s >= k:
                        return None
                    todo |= 1 << s
                if ar > 1:
                    s = g[base + 2] - ni
                    if s >= 0:
                        if s >= k:
                            return None
                        todo |= 1 << s
                    if ar > 2:
                        for s in g[base + 3 : base + 1 + ar]:
                            if s - ni >= k:
                                return None
                            if s >= ni:
                                todo |= 1 << (s - ni)
        found.reverse()
        level = [0] * nn
        stages = []
        for k in found:
            base = k * nl
            ar = arity_of(g[base], 0)
            d = 0
            if ar:
                s = g[base + 1] - ni
                if s >= 0:
                    d = level[s]
                if ar > 1:
                    s = g[base + 2] - ni
                    if s >= 0 and level[s] > d:
                        d = level[s]
                    if ar > 2:
                        for s in g[base + 3 : base + 1 + ar]:
                            if s >= ni and level[s - ni] > d:
                                d = level[s - ni]
            d += 1
            level[k] = d
            stages.append(d)
        return Decoded(found, stages)

    def walk_binary(self, g: memoryview, todo: int) -> Decoded | None:
        """:meth:`walk_feed_forward` when every function reads two sources (the Boolean
        and arithmetic sets): no function gene read, and the levels looked up by source
        gene (inputs at level 0). None for what that one declines, and for a source gene
        below 0 (not made by this space)."""
        ni, nl, nn = self.ni, self.nl, self.nn
        found = []
        while todo:
            k = todo.bit_length() - 1
            todo ^= 1 << k
            found.append(k)
            base = k * nl
            a = g[base + 1] - ni
            b = g[base + 2] - ni
            if a >= k or b >= k or a < -ni or b < -ni:
                return None
            if a >= 0:
                todo |= 1 << a
            if b >= 0:
                todo |= 1 << b
        found.reverse()
        level = [0] * (ni + nn)
        stages = []
        for k in found:
            base = k * nl
            a = level[g[base + 1]]
            b = level[g[base + 2]]
            d = (a if a > b else b) + 1
            level[ni + k] = d
            stages.append(d)
        return Decoded(found, stages)
