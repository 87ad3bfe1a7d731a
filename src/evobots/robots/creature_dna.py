"""Seed 001's creature DNA decoded into links: one flat link per gene, then the recurrence expanded.

The framework's ``genome_to_links`` and ``expandLinks`` (seed 001, 001_e0ca6cfaada6d886.txt,
4.2); :mod:`evobots.robots.creature` builds the body plan from these links.

1. **Flat links** (:func:`decode_dna`): gene i is link i. Its parent is gene
   ``int(joint-parent · i)`` of the genes before it (the framework's ``int(parent_ind)``
   over the names seen so far); gene 0 is the root, its parent fixed to None, so its joint
   and motor values are never used. Its copies are ``int(link-recurrence · 4 + 1)``, 1..4.
2. **Recurrence** (:func:`expand_links`): starting at the root, every child gene of a link
   is copied ``copies`` times, and every copy gets its own copies of that gene's children,
   recursively, so a chain of genes with 4 copies each grows as 4^depth. Each copy gets a
   sibling index: the children of one expanded parent are numbered 2, 3, ... over all its
   child genes and copies in order (the framework's counter starts at 1 and is incremented
   before use; the root keeps 1). Links come out in the framework's depth-first order, which
   is also the order of the joints and motors. Names are made unique here (the framework's
   ``name + str(len(exp_links))`` can repeat: "1"+"12" and "11"+"2").
3. **Validity**: more than ``max_links`` links after recurrence are cut back to the first
   ``max_links`` in breadth-first order (whole generations near the root kept, the deepest
   links dropped; the full count is computed, never built); NaN or out-of-range values are
   clipped into [0, 0.9999] or rejected (:func:`repair_dna`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..genomes.creature import GENE_INDEX, GENE_LENGTH, GENE_NAMES, GENE_SCALES, TOP

Repair = Literal["clip", "reject"]

_I = GENE_INDEX


class CreatureError(ValueError):
    """DNA that cannot be decoded (or that ``repair="reject"`` refuses); ``reasons`` says
    why, one line each."""

    def __init__(self, reasons: list[str]) -> None:
        super().__init__("; ".join(reasons))
        self.reasons = reasons


# --------------------------------------------------------------------------- flat links
@dataclass(frozen=True)
class FlatLink:
    """One gene decoded with the framework's scales (angles in rad, lengths in m)."""

    index: int
    parent: int | None
    copies: int
    shape: float
    length: float
    radius: float
    mass: float
    joint_type: float
    axis: float
    rpy: tuple[float, float, float]
    xyz: tuple[float, float, float]
    waveform: float
    amp: float
    freq: float


@dataclass(frozen=True)
class ExpandedLink:
    """A link after recurrence: which gene it copies, its parent (an index into the expanded
    list), the framework's sibling index and its depth below the root."""

    name: str
    gene: int
    parent: int | None
    sibling: int
    depth: int


def as_genes(dna: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """DNA as a ``(k, 17)`` float array. A flat genome row (``CreatureSpace``'s layout) is
    reshaped and its padding (genes that are entirely NaN) dropped."""
    g = np.array(dna, dtype=np.float64)
    if g.ndim == 1:
        if g.size % GENE_LENGTH:
            raise CreatureError([f"{g.size} values is not a whole number of genes of "
                                 f"{GENE_LENGTH}"])
        g = g.reshape(-1, GENE_LENGTH)
        g = g[~np.isnan(g).all(axis=1)]
    if g.ndim != 2 or g.shape[1] != GENE_LENGTH:
        raise CreatureError([f"DNA must be genes of {GENE_LENGTH} values, got shape "
                             f"{g.shape}"])
    if len(g) == 0:
        raise CreatureError(["DNA has no genes"])
    return g


def repair_dna(dna: np.ndarray | Sequence[Sequence[float]], repair: Repair = "clip"
               ) -> tuple[np.ndarray, list[str]]:
    """``(genes, notes)``: NaN values set to 0 and values outside [0, 1) clipped into
    [0, 0.9999] (the framework's own clip), each kind of repair noted once; with
    ``repair="reject"`` any such value raises :class:`CreatureError` instead."""
    g = as_genes(dna)
    notes: list[str] = []
    nan = np.isnan(g)
    low = ~nan & (g < 0.0)
    high = ~nan & (g >= 1.0)
    for mask, what, fix in ((nan, "NaN", "set to 0"), (low, "below 0", "clipped to 0"),
                            (high, "1 or more", f"clipped to {TOP}")):
        if mask.any():
            rows, cols = np.nonzero(mask)
            where = ", ".join(f"gene {r} {GENE_NAMES[c]}" for r, c in
                              zip(rows[:3].tolist(), cols[:3].tolist(), strict=True))
            more = f" and {rows.size - 3} more" if rows.size > 3 else ""
            verb = fix if repair == "clip" else "rejected"
            notes.append(f"{rows.size} value(s) {what} ({where}{more}): {verb}")
    if notes and repair == "reject":
        raise CreatureError(notes)
    g = np.where(nan, 0.0, g)
    g = np.where(g >= 1.0, TOP, np.maximum(g, 0.0))
    return g, notes


def decode_dna(dna: np.ndarray | Sequence[Sequence[float]],
               scales: np.ndarray | None = None) -> list[FlatLink]:
    """The flat links of DNA (values outside [0, 1) are clipped first, silently; use
    :func:`repair_dna` to hear about them), decoded with ``scales`` (a gene spec's 17
    scales, :func:`evobots.genomes.creature.gene_scales`; the common spec by default)."""
    g, _ = repair_dna(dna, "clip")
    s = g * (GENE_SCALES if scales is None else scales)
    k = len(g)
    # Gene i (i >= 1) picks among the i links before it; the root's own pick is discarded.
    parents = np.floor(g[:, _I["joint-parent"]] * np.arange(k)).astype(np.int64)
    copies = np.floor(s[:, _I["link-recurrence"]] + 1.0).astype(np.int64)
    rpy = s[:, [_I["joint-origin-rpy-1"], _I["joint-origin-rpy-2"], _I["joint-origin-rpy-3"]]]
    xyz = s[:, [_I["joint-origin-xyz-1"], _I["joint-origin-xyz-2"], _I["joint-origin-xyz-3"]]]
    links = []
    for i in range(k):
        r, x = rpy[i].tolist(), xyz[i].tolist()
        links.append(FlatLink(
            index=i,
            parent=None if i == 0 else int(parents[i]),
            copies=int(copies[i]),
            shape=float(s[i, _I["link-shape"]]),
            length=float(s[i, _I["link-length"]]),
            radius=float(s[i, _I["link-radius"]]),
            mass=float(s[i, _I["link-mass"]]),
            joint_type=float(s[i, _I["joint-type"]]),
            axis=float(s[i, _I["joint-axis-xyz"]]),
            rpy=(r[0], r[1], r[2]),
            xyz=(x[0], x[1], x[2]),
            waveform=float(s[i, _I["control-waveform"]]),
            amp=float(s[i, _I["control-amp"]]),
            freq=float(s[i, _I["control-freq"]]),
        ))
    return links


# --------------------------------------------------------------------------- recurrence
def expanded_count(flat: Sequence[FlatLink]) -> int:
    """How many links the full recurrence makes (exact; it may be astronomically many)."""
    children = _children(flat)
    size = [1] * len(flat)
    for f in reversed(range(len(flat))):
        size[f] = 1 + sum(flat[c].copies * size[c] for c in children[f])
    return size[0]


def _children(flat: Sequence[FlatLink]) -> list[list[int]]:
    children: list[list[int]] = [[] for _ in flat]
    for lk in flat:
        if lk.parent is not None:
            children[lk.parent].append(lk.index)
    return children


def expand_links(flat: Sequence[FlatLink], max_links: int = 64
                 ) -> tuple[list[ExpandedLink], int]:
    """``(links, total)``: the recurrence expanded in the framework's depth-first order,
    keeping at most the first ``max_links`` links in breadth-first order, and the number of
    links the full expansion has."""
    if max_links < 1:
        raise ValueError("max_links must be >= 1")
    children = _children(flat)
    # Breadth-first: (gene, parent node, sibling index, depth) per node, and each node's
    # children in the framework's order (child genes in gene order, then their copies).
    nodes: list[tuple[int, int | None, int, int]] = [(0, None, 1, 0)]
    kids: list[list[int]] = [[]]
    head = 0
    while head < len(nodes) and len(nodes) < max_links:
        gene, _, _, depth = nodes[head]
        sibling = 1
        for c in children[gene]:
            for _ in range(flat[c].copies):
                if len(nodes) >= max_links:
                    break
                sibling += 1
                kids[head].append(len(nodes))
                nodes.append((c, head, sibling, depth + 1))
                kids.append([])
        head += 1
    # Depth-first pre-order over the kept tree: the framework's link, joint and motor order.
    order: list[int] = []
    stack = [0]
    while stack:
        node = stack.pop()
        order.append(node)
        stack.extend(reversed(kids[node]))
    position = {node: i for i, node in enumerate(order)}
    out = []
    for i, node in enumerate(order):
        gene, parent, sibling, depth = nodes[node]
        out.append(ExpandedLink(
            name="0" if i == 0 else f"{gene}_{i}",
            gene=gene,
            parent=None if parent is None else position[parent],
            sibling=sibling,
            depth=depth,
        ))
    return out, expanded_count(flat)
