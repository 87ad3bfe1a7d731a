"""The creature framework's DNA files (seed 001's ``elite_<generation>.csv``): one gene per line.

The framework's ``Genome.to_csv`` writes every value as ``str(value) + ","`` and ends each
gene with a newline, so each line carries a trailing comma; ``Genome.from_csv`` splits on
newlines and commas and drops empty fields. :func:`read_dna_csv` accepts exactly that (blank
lines ignored, trailing commas allowed) but, unlike the framework, refuses anything else
with one line naming the file and line: a gene of other than 17 values, a value that is no
number (an empty field between two commas included, which the framework would silently
drop, shifting every later value of the gene), a value outside [0, 1] or NaN, a file with no
genes. :func:`write_dna_csv` writes the framework's format with ``repr`` floats, so a file
read back gives the same array bit for bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..genomes.creature import GENE_LENGTH, GENE_NAMES


def parse_dna_csv(text: str, source: str = "<text>") -> np.ndarray:
    """The ``(k, 17)`` genes of DNA CSV ``text``; errors name ``source`` and the line."""
    genes: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        fields = line.split(",")
        while fields and not fields[-1].strip():
            fields.pop()  # the framework's trailing comma (or several)
        where = f"{source}, line {lineno}"
        if len(fields) != GENE_LENGTH:
            raise UserError(f"{where}: {len(fields)} values, a gene has {GENE_LENGTH}")
        values = []
        for col, field in enumerate(fields):
            s = field.strip()
            what = f"{where}, value {col + 1} ({GENE_NAMES[col]})"
            try:
                v = float(s)
            except ValueError:
                raise UserError(f"{what}: {s!r} is not a number") from None
            if not 0.0 <= v <= 1.0:  # NaN fails this too
                raise UserError(f"{what}: {s} is outside [0, 1]")
            values.append(v)
        genes.append(values)
    if not genes:
        raise UserError(f"{source}: no genes (the file is empty)")
    return np.array(genes, dtype=np.float64)


def read_dna_csv(path: str | Path) -> np.ndarray:
    """The ``(k, 17)`` genes of a framework DNA file; a :class:`UserError` (one line naming
    the file and line number) for anything that is not one."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise UserError(f"{p}: cannot read DNA: {reason}") from None
    return parse_dna_csv(text, str(p))


def format_dna_csv(genes: np.ndarray) -> str:
    """DNA in the framework's format: each value followed by a comma, one gene per line."""
    g = np.asarray(genes, dtype=np.float64)
    if g.ndim != 2 or g.shape[1] != GENE_LENGTH or len(g) == 0:
        raise ValueError(f"DNA must be a non-empty (k, {GENE_LENGTH}) array, got {g.shape}")
    if not ((g >= 0.0) & (g <= 1.0)).all():
        raise ValueError("DNA values must lie in [0, 1] (no NaN)")
    return "".join("".join(f"{float(v)!r}," for v in gene) + "\n" for gene in g)


def write_dna_csv(genes: np.ndarray, path: str | Path,
                  gene_spec: str | dict[str, float] | None = None) -> Path:
    """Write DNA to ``path`` in the framework's format; returns the path. With
    ``gene_spec``, the spec goes beside it in ``PATH.json`` (the framework's format has no
    room for it: its ``from_csv`` reads every field as a number)."""
    p = Path(path)
    p.write_text(format_dna_csv(genes), encoding="utf-8")
    if gene_spec is not None:
        spec_path(p).write_text(json.dumps({"gene_spec": gene_spec}) + "\n", encoding="utf-8")
    return p


def spec_path(path: Path) -> Path:
    """Where a DNA file's gene spec is kept: ``FILE.csv.json``."""
    return path.with_name(path.name + ".json")


def read_gene_spec(path: str | Path) -> str | dict[str, float] | None:
    """The gene spec recorded beside a DNA file, or None when there is none; a
    :class:`UserError` for a sidecar that is not one."""
    sp = spec_path(Path(path))
    if not sp.exists():
        return None
    try:
        data = json.loads(sp.read_text(encoding="utf-8"))
        spec = data["gene_spec"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise UserError(f"{sp}: not a gene spec file ({type(e).__name__})") from None
    if not isinstance(spec, str | dict):
        raise UserError(f"{sp}: gene_spec must be a name or a table of scales")
    return spec
