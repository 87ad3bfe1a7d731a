"""What each gene of a CGP genome may hold, and the draws of new values that sample and mutate it.

:class:`GeneDraws` holds, per gene position of one :class:`~evobots.genomes.cgp.CGPSpace`,
its kind (function, source, parameter or output gene), the nodes it may read and its number
of choices, and draws new values for genes: all at once in numpy, or a mutation's few genes
one by one in Python, with the same draws and values (``tests/test_cgp_equivalence.py``
checks both against the plain formula).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

FUNCTION, SOURCE, PARAM, OUTPUT = 0, 1, 2, 3
#: Mutations of up to this many genes draw their values in Python, more in numpy.
SMALL_DRAW = 32


class GeneDraws:
    """The genes of one CGP shape (a ``CGPSpace``'s fields; ``arity``: the source genes of
    a node): per position its kind and the values it may take, and draws of new values
    (``draw``; ``draw_list`` for a few genes as lists)."""

    def __init__(self, n_inputs: int, n_outputs: int, rows: int, columns: int, arity: int,
                 n_params: int, n_functions: int, param_levels: int, mode: str,
                 levels_back: int | None, recurrent_probability: float) -> None:
        self.n_inputs, self.n_nodes = n_inputs, rows * columns
        self.n_functions, self.param_levels = n_functions, param_levels
        self.recurrent = mode == "recurrent"
        self.recurrent_probability = recurrent_probability
        #: Per gene position: its kind and the source ranges it may take.
        self.genes = _genes(n_inputs, n_outputs, rows, columns, arity, n_params, n_functions,
                            param_levels, mode, levels_back)

    def draw(self, rng: np.random.Generator, pos: np.ndarray,
             current: np.ndarray | None = None) -> np.ndarray:
        """New values for the genes at positions ``pos``; different from ``current`` where
        the gene has more than one choice (a mutation that always changes something)."""
        if not self.recurrent:
            return self._draw_fixed(rng, pos, current)
        g = self.genes
        ni = self.n_inputs
        kind = g["kind"][pos]
        recurrent = (kind == SOURCE) & (rng.random(len(pos)) < self.recurrent_probability)
        lo = np.where(recurrent, g["rlo"][pos], g["lo"][pos])
        hi = np.where(recurrent, self.n_nodes, g["hi"][pos])
        # A source gene picks one of `ni` inputs (never for a recurrent link) or a node in
        # [lo, hi); the function and parameter genes pick from their own counts.
        n_in = np.where(recurrent, 0, ni)
        size = np.where(kind == FUNCTION, self.n_functions,
                        np.where(kind == PARAM, self.param_levels, n_in + hi - lo))
        size = np.maximum(size, 1)
        if current is None:
            r = (rng.random(len(pos)) * size).astype(np.int64)
        else:
            # The current value's rank in the gene's choices (or -1 when it is not one of
            # them, e.g. a recurrent gene that now draws a feed-forward value).
            cur = np.asarray(current, dtype=np.int64)
            node = cur - ni
            is_src = (kind == SOURCE) | (kind == OUTPUT)
            rank = np.where(~is_src, cur,
                            np.where(cur < n_in, cur,
                                     np.where((node >= lo) & (node < hi), n_in + node - lo, -1)))
            many = size > 1
            r = (rng.random(len(pos)) * np.where(many & (rank >= 0), size - 1, size)).astype(
                np.int64)
            r = np.where(many & (rank >= 0) & (r >= rank), r + 1, r)
        r = np.minimum(r, size - 1)
        src = (kind == SOURCE) | (kind == OUTPUT)
        value = np.where(src & (r >= n_in), ni + lo + (r - n_in), r)
        return value.astype(np.int64)

    def _draw_fixed(self, rng: np.random.Generator, pos: np.ndarray,
                    current: np.ndarray | None) -> np.ndarray:
        """:meth:`draw` without recurrent links (every gene's choices fixed): the same
        draws and values in fewer numpy calls."""
        if current is not None and len(pos) <= SMALL_DRAW:
            return self._draw_few(rng, pos, current)
        ni = self.n_inputs
        # Per gene: its number of choices, the first node it may read, whether it is a
        # source (0/1), whether it has more than one choice (0/1); one gather for all.
        size, lo, src, many = self._gene_table.take(pos, axis=0).T
        if current is None:
            r = (rng.random(len(pos)) * size).astype(np.int64)
        else:
            # The current value's rank in the gene's choices: a node reference's is
            # ``ni + node - lo`` (= value - lo), in [ni, size) when it is one of them;
            # any other's is the value, in [0, size) when it is one of them (and the
            # draw skips it when it is at least 0).
            cur = np.asarray(current, dtype=np.int64)
            node_ref = src & (cur >= ni)
            rank = cur - lo * node_ref
            off = (rank < ni * node_ref) | (node_ref & (rank >= size))
            other = many > off  # more than one choice, and the current one among them
            r = (rng.random(len(pos)) * (size - other)).astype(np.int64)
            r += other & (r >= rank)  # skip the current value
        np.minimum(r, size - 1, out=r)
        return r + lo * (src & (r >= ni))

    def _draw_few(self, rng: np.random.Generator, pos: np.ndarray, current: np.ndarray
                  ) -> np.ndarray:
        """:meth:`_draw_fixed` of a few genes, one at a time in Python (a mutation's few
        dozen genes cost less so than in two dozen numpy calls)."""
        return np.array(self.draw_list(rng, pos.tolist(), np.asarray(current).tolist()),
                        dtype=np.int64)

    def draw_list(self, rng: np.random.Generator, pos: list[int], current: list[int]
                  ) -> list[int]:
        """:meth:`_draw_few` on lists: the same one draw per gene and the same arithmetic
        (``int()`` truncates as ``astype`` does)."""
        size_of, lo_of, src_of = self._gene_lists
        ni = self.n_inputs
        out = []
        for p, c, u in zip(pos, current, rng.random(len(pos)).tolist(), strict=True):
            size, src = size_of[p], src_of[p]
            if src and c >= ni:  # a node reference: its rank is value - lo, in [ni, size)
                rank = c - lo_of[p]
                other = size > 1 and ni <= rank < size
            else:
                rank = c
                other = size > 1 and rank >= 0
            r = int(u * (size - other))
            if other and r >= rank:  # skip the current value
                r += 1
            if r > size - 1:
                r = size - 1
            out.append(lo_of[p] + r if src and r >= ni else r)
        return out

    @cached_property
    def _gene_table(self) -> np.ndarray:
        """(width, 4): per gene its number of choices, the first node it may read, whether
        it is a source gene and whether it has more than one choice (the last two 0/1)."""
        g = self.genes
        return np.stack([g["size"], g["lo"], g["src"], g["size"] > 1], axis=1).astype(np.int64)

    @cached_property
    def _gene_lists(self) -> tuple[list[int], list[int], list[bool]]:
        """Per gene position as Python lists: its number of choices, the first node it
        may read and whether it is a source (or output) gene."""
        g = self.genes
        return g["size"].tolist(), g["lo"].tolist(), g["src"].tolist()

    @cached_property
    def kind_list(self) -> list[int]:
        """Per gene position its kind, as a list."""
        return self.genes["kind"].tolist()


def _genes(ni: int, n_outputs: int, rows: int, columns: int, arity: int, n_params: int,
           n_functions: int, param_levels: int, mode: str, levels_back: int | None
           ) -> dict[str, np.ndarray]:
    """Per gene position: its kind, the first and end node of its feed-forward range
    [lo, hi) and the first of its recurrent range [rlo, N), its number of choices and
    whether it is a source (or output) gene."""
    n = rows * columns
    node_length = 1 + arity + n_params
    width = n * node_length + n_outputs
    kind = np.empty(width, dtype=np.int64)
    # Feed-forward range of nodes [lo, hi), and the recurrent one [rlo, n).
    lo = np.zeros(width, dtype=np.int64)
    hi = np.zeros(width, dtype=np.int64)
    rlo = np.zeros(width, dtype=np.int64)
    lb = columns if levels_back is None else min(levels_back, columns)
    for k in range(n):
        base = k * node_length
        col = k // rows
        kind[base] = FUNCTION
        s = slice(base + 1, base + 1 + arity)
        kind[s] = SOURCE
        if mode == "cyclic":
            lo[s], hi[s] = 0, n
        elif mode == "recurrent":
            lo[s], hi[s], rlo[s] = 0, col * rows, col * rows
        else:
            lo[s], hi[s] = max(0, col - lb) * rows, col * rows
        kind[base + 1 + arity : base + node_length] = PARAM
    out = slice(n * node_length, width)
    kind[out] = OUTPUT
    lo[out], hi[out] = 0, n
    # Without recurrent links every gene's number of choices is fixed.
    size = np.where(kind == FUNCTION, n_functions,
                    np.where(kind == PARAM, param_levels, ni + hi - lo))
    return {"kind": kind, "lo": lo, "hi": hi, "rlo": rlo,
            "n_in": np.full(width, ni, dtype=np.int64), "size": np.maximum(size, 1),
            "src": (kind == SOURCE) | (kind == OUTPUT)}
