"""Seed 001's creature DNA: a variable-length list of genes of 17 floats in [0, 1), one per
body part, with the creature framework's variation operators.

The seed (001_e0ca6cfaada6d886.txt, 4.2 and 4.4) evolves PyBullet creatures with the public
coursework framework of modules ``genome``, ``creature``, ``population`` and ``simulation``.
Its DNA is a list of genes; :data:`GENE_SPEC` names the 17 values of a gene and the scale each
is multiplied by when decoded (:mod:`evobots.robots.creature` turns DNA into a body).

A population is one float64 array with a row of ``max_genes * 17`` values per creature: gene
``g`` occupies columns ``17 g .. 17 g + 16``, the genes an individual has come first, and the
unused genes after them are NaN (the padding of this variable-length genome, like ``-1`` in
:mod:`evobots.genomes.strings`).

Variation, as the framework's GA applies it to each child (crossover, point mutation, shrink,
grow), with the framework's own behaviour kept selectable where it is odd:

- **crossover**: cut and splice, one cut point in each parent's gene list. ``splice`` (the
  default) gives ``a[:i] + b[j:]`` (``1 <= i <= len(a)``, so the child keeps ``a``'s root
  gene), capped at ``max_genes``. ``framework`` reproduces the framework's ``crossover``:
  ``a[i:] + b[j:]`` with ``0 <= i < len(a)``, ``0 <= j < len(b)``, cut back to ``len(a)``;
  it keeps ``a``'s *tail*, so the root gene survives only when ``i = 0``. The framework
  crosses every child, ignoring any crossover-rate setting (the seed's Table 1 varies a
  crossover rate of 0.5 and 0.7 that its code never reads); :meth:`CreatureSpace.crossover`
  honours ``rate``, the probability that a pair is crossed at all.
- **point mutation** (:meth:`CreatureSpace.mutate`, driven by the GA's per-gene rate): the
  framework's ``point_mutate`` adds a fixed +0.1 to each chosen value and clips to
  [0, 0.9999], so a value can only ever go up and ends stuck at 0.9999 (``point_mode =
  "framework"``). The default ``"step"`` adds a uniform step in ``[-point_step,
  +point_step]`` instead, clipped the same way.
- **shrink** (``shrink_rate``): drop one gene chosen uniformly (the root gene included, as in
  the framework), never below ``min_genes``.
- **grow** (``grow_rate``): append one random gene, never above ``max_genes`` (the framework
  has no cap). The GA applies both through :meth:`CreatureSpace.vary`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import operators as ops
from .base import GenomeSpace

#: The 17 values of a gene, in order, and the scale each is multiplied by (the framework's
#: ``Genome.get_gene_spec``).
GENE_SPEC: tuple[tuple[str, float], ...] = (
    ("link-shape", 1.0),
    ("link-length", 1.0),
    ("link-radius", 1.0),
    ("link-recurrence", 4.0),
    ("link-mass", 1.0),
    ("joint-type", 1.0),
    ("joint-parent", 1.0),
    ("joint-axis-xyz", 1.0),
    ("joint-origin-rpy-1", 2.0 * math.pi),
    ("joint-origin-rpy-2", 2.0 * math.pi),
    ("joint-origin-rpy-3", 2.0 * math.pi),
    ("joint-origin-xyz-1", 1.0),
    ("joint-origin-xyz-2", 1.0),
    ("joint-origin-xyz-3", 1.0),
    ("control-waveform", 1.0),
    ("control-amp", 0.25),
    ("control-freq", 1.0),
)
GENE_LENGTH = len(GENE_SPEC)
GENE_NAMES: tuple[str, ...] = tuple(name for name, _ in GENE_SPEC)
GENE_INDEX: dict[str, int] = {name: i for i, name in enumerate(GENE_NAMES)}
GENE_SCALES = np.array([scale for _, scale in GENE_SPEC])
#: Public copies of the framework differ in ``get_gene_spec``: the scales of link-length,
#: link-radius and link-recurrence were changed between course versions, so one elite CSV
#: decodes to different bodies under different copies. A CSV does not record which; these
#: are the variants seen in public copies, named ``length/recurrence`` (radius 1 unless
#: named). ``"1/4"`` is the common one and :data:`GENE_SPEC`.
GENE_SPEC_VARIANTS: dict[str, dict[str, float]] = {
    "1/4": {},
    "2/3": {"link-length": 2.0, "link-recurrence": 3.0},
    "2/2": {"link-length": 2.0, "link-recurrence": 2.0},
    "1/3-r0.5": {"link-radius": 0.5, "link-recurrence": 3.0},
}
DEFAULT_GENE_SPEC = "1/4"
#: The largest value a gene holds: the framework clips mutated values to 0.9999, which keeps
#: ``int(joint-parent * n)`` below n and ``int(recurrence)`` below the scale.
TOP = 0.9999



def gene_scales(spec: str | dict[str, float] = DEFAULT_GENE_SPEC) -> np.ndarray:
    """The 17 scales of a gene spec: a variant's name (:data:`GENE_SPEC_VARIANTS`) or a
    table of per-gene scales, each gene named as in :data:`GENE_NAMES`, the rest as in the
    common spec. Raises ``ValueError`` naming the unknown variant or gene."""
    if isinstance(spec, str):
        if spec not in GENE_SPEC_VARIANTS:
            raise ValueError(f"gene spec {spec!r}: must be one of "
                             f"{', '.join(GENE_SPEC_VARIANTS)} or a table of per-gene scales")
        table = GENE_SPEC_VARIANTS[spec]
    else:
        table = spec
    scales = GENE_SCALES.copy()
    for name, scale in table.items():
        if name not in GENE_INDEX:
            raise ValueError(f"gene spec: no gene {name!r} (genes: {', '.join(GENE_NAMES)})")
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"gene spec: {name} = {scale!r} must be a positive number")
        scales[GENE_INDEX[name]] = float(scale)
    return scales


def gene_spec_name(spec: str | dict[str, float]) -> str:
    """A spec as one short string: the variant's name, or ``name=scale`` pairs."""
    if isinstance(spec, str):
        return spec
    for name, table in GENE_SPEC_VARIANTS.items():
        if np.array_equal(gene_scales(table), gene_scales(spec)):
            return name
    return ",".join(f"{k}={v:g}" for k, v in sorted(spec.items()))


PointMode = Literal["step", "framework"]
CrossoverStyle = Literal["splice", "framework"]


@dataclass(frozen=True)
class CreatureSpace(GenomeSpace):
    """Variable-length creature DNA of ``min_genes .. max_genes`` genes of 17 floats.

    ``sample`` draws ``start_min_genes .. start_genes`` genes per creature (``start_min_genes``
    None: ``min_genes``); the framework starts every creature with exactly 3 genes
    (``start_min_genes = start_genes = 3``).
    """

    max_genes: int = 16
    min_genes: int = 1
    start_genes: int = 3
    start_min_genes: int | None = None
    shrink_rate: float = 0.25
    grow_rate: float = 0.1
    point_step: float = 0.1
    point_mode: PointMode = "step"
    crossover_style: CrossoverStyle = "splice"

    def __post_init__(self) -> None:
        if not 1 <= self.min_genes <= self.max_genes:
            raise ValueError(f"creature genes: need 1 <= min_genes ({self.min_genes}) <= "
                             f"max_genes ({self.max_genes})")
        lo = self.start_lo
        if not self.min_genes <= lo <= self.start_genes <= self.max_genes:
            raise ValueError(f"creature genes: need min_genes <= start_min_genes ({lo}) <= "
                             f"start_genes ({self.start_genes}) <= max_genes")
        for name in ("shrink_rate", "grow_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"creature genes: {name} must be in [0, 1]")
        if not 0.0 < self.point_step <= 1.0:
            raise ValueError("creature genes: point_step must be in (0, 1]")

    # ------------------------------------------------------------------ layout
    @property
    def width(self) -> int:
        return self.max_genes * GENE_LENGTH

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.float64)

    def real_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Genes in [0, 1) when every creature has ``max_genes`` genes (``min_genes =
        max_genes``): a body plan of fixed size whose shape and motors are real numbers. A
        variable number of genes is no vector space: None."""
        if self.min_genes != self.max_genes:
            return None
        return np.zeros(self.width), np.full(self.width, np.nextafter(1.0, 0.0))

    @property
    def start_lo(self) -> int:
        return self.min_genes if self.start_min_genes is None else self.start_min_genes

    def _genes3(self, pop: np.ndarray) -> np.ndarray:
        """``(n, max_genes, 17)`` view of a population."""
        return pop.reshape(len(pop), self.max_genes, GENE_LENGTH)

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        """Genes (body parts) of each creature: those not entirely NaN."""
        pop = np.atleast_2d(pop)
        return (~np.isnan(self._genes3(pop)).all(axis=2)).sum(axis=1).astype(np.int64)

    def _valid(self, pop: np.ndarray) -> np.ndarray:
        return ~np.isnan(pop)

    def genes(self, genome: np.ndarray) -> np.ndarray:
        """One genome's genes as a ``(k, 17)`` array (padding dropped)."""
        row = np.asarray(genome, dtype=np.float64).reshape(self.max_genes, GENE_LENGTH)
        return row[~np.isnan(row).all(axis=1)].copy()

    def pack(self, dnas: list[np.ndarray]) -> np.ndarray:
        """A population from ``(k, 17)`` gene arrays (``k <= max_genes``)."""
        pop = np.full((len(dnas), self.max_genes, GENE_LENGTH), np.nan)
        for i, dna in enumerate(dnas):
            g = np.asarray(dna, dtype=np.float64).reshape(-1, GENE_LENGTH)
            if len(g) > self.max_genes:
                raise ValueError(f"creature {i}: {len(g)} genes, at most {self.max_genes}")
            pop[i, : len(g)] = g
        return pop.reshape(len(dnas), self.width)

    def from_genes(self, genes: np.ndarray) -> np.ndarray:
        """One genome row from ``(k, 17)`` genes (the inverse of :meth:`genes`)."""
        return self.pack([np.asarray(genes, dtype=np.float64)])[0]

    @staticmethod
    def _pad_after(pop3: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """NaN every gene at or after ``counts[i]`` (in place), return the flat array."""
        pop3[np.arange(pop3.shape[1])[None, :] >= counts[:, None]] = np.nan
        return pop3.reshape(len(pop3), -1)

    # ------------------------------------------------------------------ sampling
    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        counts = rng.integers(self.start_lo, self.start_genes + 1, size=n)
        pop3 = rng.random((n, self.max_genes, GENE_LENGTH))
        return self._pad_after(pop3, counts)

    # ------------------------------------------------------------------ point mutation
    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Mutate the masked values (padding never): a fixed +``point_step``
        (``point_mode="framework"``) or a uniform step in ±``point_step``, clipped to
        [0, 0.9999] as the framework clips."""
        mask = mask & self._valid(pop)
        out = pop.copy()
        k = int(mask.sum())
        if k == 0:
            return out
        if self.point_mode == "framework":
            step: np.ndarray | float = self.point_step
        else:
            step = rng.uniform(-self.point_step, self.point_step, size=k)
        out[mask] = np.clip(pop[mask] + step, 0.0, TOP)
        return out

    def mutate_points(self, rng: np.random.Generator, pop: np.ndarray, n: int) -> np.ndarray:
        """Exactly ``n`` point mutations spread uniformly over all values of real genes."""
        if n <= 0 or len(pop) == 0:
            return pop
        # A creature's values are the first 17·k columns of its row, so value counts index
        # columns directly.
        rows, cols = ops.point_positions(rng, self.gene_counts(pop) * GENE_LENGTH, n)
        mask = np.zeros(pop.shape, dtype=bool)
        mask[rows, cols] = True
        return self.mutate(rng, pop, mask)

    # ------------------------------------------------------------------ crossover
    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Cut-and-splice crossover of each pair with probability ``rate`` (``kind`` is
        ignored: genes are whole body parts, spliced at one cut in each parent). Child 1 is
        ``a`` spliced with ``b``, child 2 ``b`` with ``a``, each with its own cuts; uncrossed
        pairs are copied unchanged."""
        n = len(a)
        if n == 0:
            return a.copy(), b.copy()
        la, lb = self.gene_counts(a), self.gene_counts(b)
        c1 = self._splice(rng, a, b, la, lb)
        c2 = self._splice(rng, b, a, lb, la)
        keep = ~(rng.random(n) < rate)
        c1[keep], c2[keep] = a[keep], b[keep]
        return c1, c2

    def _splice(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                la: np.ndarray, lb: np.ndarray) -> np.ndarray:
        """One child per row: genes ``a[sa : sa + ta]`` then ``b[sb : sb + tb]``, cut to
        ``cap`` genes, gathered for the whole batch at once."""
        la, lb = np.maximum(la, 1), np.maximum(lb, 1)
        if self.crossover_style == "framework":
            sa = rng.integers(0, la)
            ta = la - sa
            sb = rng.integers(0, lb)
            cap = np.minimum(la, self.max_genes)
        else:
            sa = np.zeros_like(la)
            ta = rng.integers(1, la + 1)
            sb = rng.integers(0, lb)
            cap = np.full_like(la, self.max_genes)
        tb = lb - sb
        length = np.minimum(ta + tb, cap)
        g = self.max_genes
        pos = np.arange(g)[None, :]
        from_a = pos < ta[:, None]
        src = np.where(from_a, sa[:, None] + pos, sb[:, None] + pos - ta[:, None])
        src = np.clip(src, 0, g - 1)
        rows = np.arange(len(a))[:, None]
        a3, b3 = self._genes3(a), self._genes3(b)
        child = np.where(from_a[..., None], a3[rows, src], b3[rows, src])
        child = self._pad_after(child, length)
        # A child shorter than min_genes is not a legal genome: keep the first parent.
        short = length < self.min_genes
        child[short] = a[short]
        return child

    # ------------------------------------------------------------------ shrink / grow
    def shrink(self, rng: np.random.Generator, pop: np.ndarray, rate: float | None = None
               ) -> np.ndarray:
        """Each creature loses one uniformly chosen gene with probability ``rate``
        (default ``shrink_rate``), unless it has only ``min_genes``."""
        rate = self.shrink_rate if rate is None else rate
        n = len(pop)
        counts = self.gene_counts(pop)
        hit = (rng.random(n) < rate) & (counts > self.min_genes)
        drop = np.minimum((rng.random(n) * counts).astype(np.int64), np.maximum(counts - 1, 0))
        if not hit.any():
            return pop.copy()
        g = self.max_genes
        pos = np.arange(g)[None, :]
        src = np.where(hit[:, None] & (pos >= drop[:, None]), pos + 1, pos)
        src = np.minimum(src, g - 1)
        out = self._genes3(pop)[np.arange(n)[:, None], src]
        return self._pad_after(out, np.where(hit, counts - 1, counts))

    def grow(self, rng: np.random.Generator, pop: np.ndarray, rate: float | None = None
             ) -> np.ndarray:
        """Each creature gains one random gene at the end with probability ``rate``
        (default ``grow_rate``), unless it already has ``max_genes``."""
        rate = self.grow_rate if rate is None else rate
        n = len(pop)
        counts = self.gene_counts(pop)
        hit = (rng.random(n) < rate) & (counts < self.max_genes)
        out = self._genes3(pop).copy()
        rows = np.nonzero(hit)[0]
        out[rows, counts[rows]] = rng.random((rows.size, GENE_LENGTH))
        return out.reshape(n, self.width)

    def vary(self, rng: np.random.Generator, pop: np.ndarray,
             shrink_rate: float | None = None, grow_rate: float | None = None) -> np.ndarray:
        """The structural mutations after point mutation, in the framework's order: shrink,
        then grow (rates default to the space's own)."""
        if len(pop) == 0:
            return pop
        return self.grow(rng, self.shrink(rng, pop, shrink_rate), grow_rate)

    # ------------------------------------------------------------------ measures, JSON
    def diversity(self, pop: np.ndarray) -> float:
        """Mean over value positions (where at least two creatures have a gene) of the
        values' standard deviation relative to a uniform spread on [0, 1) (random ≈ 1)."""
        if len(pop) < 2:
            return 0.0
        valid = self._valid(pop)
        cnt = valid.sum(axis=0)
        keep = cnt >= 2
        if not keep.any():
            return 0.0
        x = np.where(valid, pop, 0.0)[:, keep]
        c = cnt[keep]
        mean = x.sum(axis=0) / c
        var = (np.where(valid[:, keep], x - mean, 0.0) ** 2).sum(axis=0) / c
        # Equal values leave only rounding noise in the variance: clones measure exactly 0.
        var[var < 1e-24] = 0.0
        return float((np.sqrt(var) * math.sqrt(12.0)).mean())

    def to_json(self, genome: np.ndarray) -> list[Any]:
        """A list of genes, each a list of 17 floats."""
        return [[float(v) for v in gene] for gene in self.genes(genome)]

    def from_json(self, data: list[Any]) -> np.ndarray:
        genes = np.asarray(data, dtype=np.float64)
        if genes.ndim != 2 or genes.shape[1] != GENE_LENGTH or len(genes) == 0:
            raise ValueError(f"creature DNA must be a non-empty list of genes of "
                             f"{GENE_LENGTH} values")
        return self.from_genes(genes)
