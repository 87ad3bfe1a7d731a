"""A run's map of elites (``archive.npz``) read back as champions to replay or adapt.

The archive keeps every elite's genome as it was evaluated and where (generation, index),
so an elite re-simulates with its own evaluation key exactly as it scored. Elites are
numbered best first (0 is the best); ``cell`` is the archive's own index of a cell.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import UserError
from ..genomes import GenomeSpace
from ..problem import Champion
from .store import RunStore


def elite_champion(store: RunStore, seed: int, space: GenomeSpace, *,
                   elite: int | None = None, cell: int | None = None) -> Champion:
    """Elite number ``elite`` (0: the best) or the elite of ``cell`` of the run's map, as a
    champion; a one-line error naming the flag when there is no such elite."""
    arrays = store.read_archive()
    n = len(arrays["fitness"])
    if cell is not None:
        hits = np.flatnonzero(arrays["cell"] == cell)
        if not hits.size:
            cells = int(arrays["cells"])
            raise UserError(f"--cell {cell}: no elite there (the map fills {n} of its {cells} "
                            f"cells, numbered 0 to {cells - 1}; `evobots show` lists them)"
                            if 0 <= cell < cells else
                            f"--cell {cell}: the map's cells are numbered 0 to {cells - 1}")
        i = int(hits[0])
    else:
        i = 0 if elite is None else elite
        if not 0 <= i < n:
            raise UserError(f"--elite {i}: the map holds {n} elites, numbered 0 (the best) "
                            f"to {n - 1}")
    return elite_at(arrays, i, seed, space)


def elite_at(arrays: dict[str, np.ndarray], i: int, seed: int,
             space: GenomeSpace) -> Champion:
    """Row ``i`` of an archive's arrays as a champion (its key from ``seed``)."""
    gen, idx = int(arrays["generation"][i]), int(arrays["index"][i])
    genome = np.asarray(arrays["genome"][i]).astype(space.dtype)
    info: dict[str, Any] = {
        "elite": i, "cell": int(arrays["cell"][i]),
        "measures": {str(name): float(v) for name, v in
                     zip(arrays["measure_names"], arrays["measures"][i], strict=True)},
    }
    return Champion(genome, float(arrays["fitness"][i]), gen, idx,
                    np.array([seed, gen, idx], dtype=np.int64), info)


def gallery_rows(arrays: dict[str, np.ndarray], k: int = 6) -> list[int]:
    """Up to ``k`` elites (rows, best first in the archive) to show: the best, then, among
    the better half, each the farthest in measure space from those already picked, so the
    gallery shows different behaviours rather than the best one's neighbours."""
    n = len(arrays["fitness"])
    if not n or k <= 0:
        return []
    lo, hi = arrays["ranges"][:, 0], arrays["ranges"][:, 1]
    points = (np.asarray(arrays["measures"]) - lo) / np.where(hi > lo, hi - lo, 1.0)
    pool = np.arange(max(1, (n + 1) // 2))
    picked = [0]
    while len(picked) < min(k, len(pool)):
        dist = np.min(np.linalg.norm(points[pool, None, :] - points[None, picked, :], axis=2),
                      axis=1)
        dist[picked] = -1.0
        picked.append(int(pool[int(np.argmax(dist))]))
    return picked
