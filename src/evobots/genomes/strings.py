"""Integer/categorical strings: an alphabet per position, fixed or variable length.

Variable-length strings (behaviour strings of 4-7 blocks, say) are rows padded with ``-1``
after their last gene. They grow and shrink by insertion/deletion mutations and by
cut-and-splice one-point crossover.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from . import operators as ops
from .base import GenomeSpace, categorical_diversity

PAD = -1


@dataclass(frozen=True)
class IntSpace(GenomeSpace):
    """Strings over ``alphabet[j]`` symbols at position j (symbols are 0..alphabet[j]-1).

    ``min_length`` set below ``len(alphabet)`` makes the length variable between the two;
    then every position shares one alphabet size. ``indel_rate`` is the chance that a
    mutation of a variable-length string inserts or deletes a gene instead of resetting it.
    """

    alphabet: tuple[int, ...]
    min_length: int | None = None
    indel_rate: float = 0.2

    def __post_init__(self) -> None:
        if not self.alphabet or min(self.alphabet) < 1:
            raise ValueError("every position needs an alphabet of at least one symbol")
        if self.variable:
            assert self.min_length is not None
            if not 1 <= self.min_length <= len(self.alphabet):
                raise ValueError("min_length must be in [1, max length]")
            if len(set(self.alphabet)) != 1:
                raise ValueError("variable-length strings need one alphabet for all positions")

    @classmethod
    def uniform(cls, values: int, n: int, min_length: int | None = None,
                indel_rate: float = 0.2) -> IntSpace:
        """``n`` genes of ``values`` symbols each (the genes are 0..values-1)."""
        call = f"IntSpace.uniform(values={values!r}, n={n!r})"
        if isinstance(values, list | tuple | np.ndarray | range):
            raise UserError(f"{call}: values is how many symbols each gene has (an int >= 1; "
                            "the genes are 0..values-1), not the symbols themselves; map "
                            "the genes to yours in the fitness function")
        for name, v in (("values", values), ("n", n)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise UserError(f"{call}: {name} must be an int >= 1")
        return cls((int(values),) * int(n), min_length, indel_rate)

    @property
    def variable(self) -> bool:
        return self.min_length is not None and self.min_length < len(self.alphabet)

    @property
    def width(self) -> int:
        return len(self.alphabet)

    @property
    def sizes(self) -> np.ndarray:
        return np.asarray(self.alphabet, dtype=np.int64)

    def lengths(self, pop: np.ndarray) -> np.ndarray:
        return (pop != PAD).sum(axis=1)

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        return self.lengths(pop).astype(np.int64)

    def _valid(self, pop: np.ndarray) -> np.ndarray:
        return pop != PAD

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        pop = (rng.random((n, self.width)) * self.sizes).astype(np.int64)
        if self.variable:
            assert self.min_length is not None
            lengths = rng.integers(self.min_length, self.width + 1, size=n)
            pop[np.arange(self.width)[None, :] >= lengths[:, None]] = PAD
        return pop

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        mask = mask & (pop != PAD)
        if not self.variable:
            return ops.random_reset(rng, pop, mask, self.sizes)
        out = pop.copy()
        rows, cols = np.nonzero(mask)
        indel = rng.random(rows.size) < self.indel_rate
        reset = np.zeros_like(mask)
        reset[rows[~indel], cols[~indel]] = True
        out = ops.random_reset(rng, out, reset, self.sizes)
        # Insertions/deletions shift the rest of the row, so apply them right to left.
        for r, c in sorted(zip(rows[indel], cols[indel], strict=True), key=lambda t: -t[1]):
            out[r] = self._indel(rng, out[r], int(c))
        return out

    def _indel(self, rng: np.random.Generator, row: np.ndarray, col: int) -> np.ndarray:
        assert self.min_length is not None
        genes = list(row[row != PAD])
        grow = rng.random() < 0.5
        if grow and len(genes) < self.width:
            genes.insert(col, int(rng.integers(0, self.alphabet[0])))
        elif len(genes) > self.min_length:
            del genes[min(col, len(genes) - 1)]
        elif len(genes) < self.width:
            genes.insert(col, int(rng.integers(0, self.alphabet[0])))
        out = np.full(self.width, PAD, dtype=row.dtype)
        out[: len(genes)] = genes
        return out

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Fixed length: position-wise. Variable length: one-point is cut-and-splice (each
        parent cut at its own point, so children's lengths change); two-point and uniform mix
        the shared prefix position-wise and keep each parent's own tail."""
        if not self.variable:
            return ops.crossover(rng, a, b, kind, rate)
        c1, c2 = a.copy(), b.copy()
        crossed = np.nonzero(rng.random(len(a)) < rate)[0]
        la, lb = self.lengths(a), self.lengths(b)
        assert self.min_length is not None
        for i in crossed:
            if kind == "one_point":
                c1[i], c2[i] = self._splice(rng, a[i], b[i], int(la[i]), int(lb[i]))
            else:
                m = int(min(la[i], lb[i]))
                if m == 0:
                    continue
                mask = ops.crossover_mask(rng, 1, m, kind)[0]
                c1[i, :m] = np.where(mask, a[i, :m], b[i, :m])
                c2[i, :m] = np.where(mask, b[i, :m], a[i, :m])
        return c1, c2

    def _splice(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray, la: int,
                lb: int) -> tuple[np.ndarray, np.ndarray]:
        assert self.min_length is not None
        lo_len, hi_len = self.min_length, self.width
        ca = int(rng.integers(0, la + 1))
        # Choose b's cut so both children keep a legal length; the interval is never empty.
        lo = max(0, ca + lb - hi_len, lo_len - la + ca)
        hi = min(lb, ca + lb - lo_len, hi_len - la + ca)
        cb = int(rng.integers(lo, hi + 1))
        g1 = np.concatenate([a[:ca], b[cb:lb]])
        g2 = np.concatenate([b[:cb], a[ca:la]])
        out1 = np.full(self.width, PAD, dtype=a.dtype)
        out2 = np.full(self.width, PAD, dtype=a.dtype)
        out1[: g1.size] = g1
        out2[: g2.size] = g2
        return out1, out2

    def diversity(self, pop: np.ndarray) -> float:
        return categorical_diversity(pop, pop != PAD)
