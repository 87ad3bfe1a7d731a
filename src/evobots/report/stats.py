"""The statistics evolutionary-computation papers report when they compare configurations.

Best fitness over seeds is rarely normal (many seeds hit the same ceiling, a few get stuck),
so the comparisons are rank-based and the intervals resampled: a percentile bootstrap CI of
the mean, the two-sided Mann-Whitney U test between every pair of cells with Holm's
step-down correction for the number of pairs, and the Vargha-Delaney A12 effect size with
its conventional magnitude (Vargha & Delaney 2000; Arcuri & Briand 2011). Fitness curves get
a t interval per generation instead, which is cheap for thousands of generations.

Every function is pure over numpy arrays, and the bootstrap's generator is seeded, so a
report of the same runs shows the same numbers.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..runs.intervals import t_interval

#: Vargha and Delaney's thresholds on max(A, 1 - A) for small, medium and large effects.
A12_THRESHOLDS = ((0.71, "large"), (0.64, "medium"), (0.56, "small"))


def _sample(x: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).ravel()
    return a[np.isfinite(a)]


#: Intervals already computed, by (sample, confidence, resamples, seed, method): a report
#: asks for a cell's interval in its page, its summary.md and its summary.csv.
_CI_MEMO: dict[tuple[bytes, float, int, int, str], tuple[float, float]] = {}
_CI_MEMO_SIZE = 200_000
#: Samples resampled in one scipy call (their resamples are held in memory at once).
_CI_BATCH_VALUES = 4_000_000


def bootstrap_ci(x: Sequence[float] | np.ndarray, confidence: float = 0.95,
                 n_resamples: int = 9999, seed: int = 0,
                 method: str = "percentile") -> tuple[float, float]:
    """The ``confidence`` bootstrap interval of the mean of ``x`` (NaNs left out).

    One value (or all values equal) has no spread to resample: its interval is the value
    itself. No values give ``(nan, nan)``. ``method`` is scipy's: "percentile" or "BCa".
    """
    return bootstrap_cis([x], confidence, n_resamples, seed, method)[0]


def bootstrap_cis(samples: Sequence[Sequence[float] | np.ndarray], confidence: float = 0.95,
                  n_resamples: int = 9999, seed: int = 0,
                  method: str = "percentile") -> list[tuple[float, float]]:
    """:func:`bootstrap_ci` of each sample, the same numbers, in few scipy calls.

    Every sample is resampled by a generator seeded with ``seed``, so samples of one size
    share their resampling indices: scipy resamples them together as the rows of one array
    (in batches), which is what makes a report of 10,000 cells take seconds.
    """
    arrays = [_sample(x) for x in samples]
    out: list[tuple[float, float] | None] = [None] * len(arrays)
    todo: dict[int, list[int]] = {}
    for i, a in enumerate(arrays):
        if len(a) == 0:
            out[i] = (math.nan, math.nan)
        elif len(a) == 1 or np.all(a == a[0]):
            out[i] = (float(a[0]), float(a[0]))
        elif (hit := _CI_MEMO.get(_ci_key(a, confidence, n_resamples, seed, method))):
            out[i] = hit
        else:
            todo.setdefault(len(a), []).append(i)
    for n, members in todo.items():
        step = max(1, _CI_BATCH_VALUES // (n * n_resamples))
        for start in range(0, len(members), step):
            chunk = members[start:start + step]
            lows, highs = _bootstrap_rows(np.stack([arrays[i] for i in chunk]), confidence,
                                          n_resamples, seed, method)
            for i, lo, hi in zip(chunk, lows, highs, strict=True):
                if not (math.isfinite(lo) and math.isfinite(hi)) and method != "percentile":
                    lo, hi = bootstrap_ci(arrays[i], confidence, n_resamples, seed,
                                          "percentile")
                if len(_CI_MEMO) >= _CI_MEMO_SIZE:
                    _CI_MEMO.clear()
                out[i] = _CI_MEMO[_ci_key(arrays[i], confidence, n_resamples, seed,
                                          method)] = (float(lo), float(hi))
    return [o if o is not None else (math.nan, math.nan) for o in out]


def _ci_key(a: np.ndarray, confidence: float, n_resamples: int, seed: int,
            method: str) -> tuple[bytes, float, int, int, str]:
    return (a.tobytes(), confidence, n_resamples, seed, method)


def _bootstrap_rows(rows: np.ndarray, confidence: float, n_resamples: int, seed: int,
                    method: str) -> tuple[np.ndarray, np.ndarray]:
    """scipy's bootstrap interval of the mean of each row of ``rows``."""
    from scipy import stats

    with warnings.catch_warnings():
        # BCa warns (and gives NaN) on degenerate resamples of tiny samples; the
        # percentile interval is what is reported then.
        warnings.simplefilter("ignore")
        res = stats.bootstrap((rows,), np.mean, n_resamples=n_resamples,
                              confidence_level=confidence, method=method, axis=-1,
                              rng=np.random.default_rng(seed))
    return (np.atleast_1d(res.confidence_interval.low),
            np.atleast_1d(res.confidence_interval.high))


def holm(p: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values, in the order given.

    Sorted ascending, the i-th smallest of m p-values is multiplied by (m - i), the
    running maximum keeps the adjusted values monotone, and they are capped at 1.
    """
    p = np.asarray(p, dtype=np.float64)
    m = len(p)
    order = np.argsort(p, kind="stable")
    scaled = (m - np.arange(m)) * p[order]
    adjusted = np.minimum(np.maximum.accumulate(scaled), 1.0)
    out = np.empty(m)
    out[order] = adjusted
    return out


def vargha_delaney_a(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """A12 = P(X > Y) + 0.5 P(X = Y) over every pair (x, y): 0.5 is no difference, 1 means
    every x beats every y."""
    a, b = _sample(x), _sample(y)
    if len(a) == 0 or len(b) == 0:
        return math.nan
    diff = a[:, None] - b[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def a12_magnitude(a: float) -> str:
    """"negligible", "small", "medium" or "large" (symmetric about 0.5)."""
    if not math.isfinite(a):
        return "-"
    d = max(a, 1.0 - a)
    return next((name for limit, name in A12_THRESHOLDS if d >= limit), "negligible")


@dataclass(frozen=True)
class Comparison:
    """One pair of cells: the Mann-Whitney U test of ``a`` against ``b`` and A12(a, b)."""

    a: str
    b: str
    u: float
    p: float
    p_holm: float
    a12: float
    magnitude: str


def mann_whitney_holm(samples: Mapping[str, Sequence[float] | np.ndarray],
                      pairs: Sequence[tuple[str, str]] | None = None) -> list[Comparison]:
    """Every pair of ``samples`` (in their order), or the given ``pairs`` of their keys: the
    two-sided Mann-Whitney U test, its Holm-corrected p-value over all the pairs tested and
    the Vargha-Delaney A12.

    A pair whose values are all equal has p = 1 (nothing to tell apart) rather than
    scipy's NaN; a pair where a side has no values is no test: its p-values are NaN and it
    is not counted in the correction. Pairs of the same sizes and method go to scipy
    together, as rows of one array: the numbers are those of one call per pair, in a
    fraction of the time (a report of thousands of cells has tens of thousands of pairs).
    """
    from scipy import stats

    todo = list(itertools.combinations(samples, 2)) if pairs is None else list(pairs)
    arrays = {k: _sample(v) for k, v in samples.items()}
    raw: list[tuple[float, float]] = [(math.nan, math.nan)] * len(todo)
    a12 = [math.nan] * len(todo)
    groups: dict[tuple[int, int, str], list[int]] = {}
    for j, (ka, kb) in enumerate(todo):
        a, b = arrays[ka], arrays[kb]
        if len(a) == 0 or len(b) == 0:
            continue
        both = np.concatenate([a, b])
        if np.all(both == a[0]):
            raw[j] = (len(a) * len(b) / 2.0, 1.0)
            groups.setdefault((len(a), len(b), ""), []).append(j)
            continue
        # scipy's "auto": exact for small samples without ties, else the normal
        # approximation; chosen per pair, since scipy would choose once for all the rows.
        ties = len(np.unique(both)) < len(both)
        method = "asymptotic" if (len(a) > 8 and len(b) > 8) or ties else "exact"
        groups.setdefault((len(a), len(b), method), []).append(j)
    for (n1, n2, method), members in groups.items():
        step = max(1, 1_000_000 // (n1 * n2 + n1 + n2))
        for start in range(0, len(members), step):
            chunk = members[start:start + step]
            xs = np.stack([arrays[todo[j][0]] for j in chunk])
            ys = np.stack([arrays[todo[j][1]] for j in chunk])
            diff = xs[:, :, None] - ys[:, None, :]
            effect = ((diff > 0).sum(axis=(1, 2)) + 0.5 * (diff == 0).sum(axis=(1, 2))) / (
                n1 * n2)
            for j, e in zip(chunk, effect, strict=True):
                a12[j] = float(e)
            if not method:
                continue
            res = stats.mannwhitneyu(xs, ys, alternative="two-sided", method=method, axis=-1)
            for j, u, p in zip(chunk, np.atleast_1d(res.statistic), np.atleast_1d(res.pvalue),
                               strict=True):
                raw[j] = (float(u), float(p))
    p_raw = np.array([p for _, p in raw], dtype=np.float64)
    tested = np.isfinite(p_raw)
    adjusted = np.full(len(raw), math.nan)
    adjusted[tested] = holm(p_raw[tested])
    return [Comparison(ka, kb, u, p, float(ph), e, a12_magnitude(e))
            for (ka, kb), (u, p), ph, e in zip(todo, raw, adjusted, a12, strict=True)]


def pad_curves(curves: Sequence[Sequence[float] | np.ndarray]) -> np.ndarray:
    """Best-so-far curves as one (runs, generations) array: a run that stopped early (it
    reached its target) keeps its last best-so-far for the generations it did not run."""
    arrays = [np.maximum.accumulate(np.asarray(c, dtype=np.float64)) for c in curves if len(c)]
    if not arrays:
        return np.zeros((0, 0))
    n = max(len(c) for c in arrays)
    return np.stack([np.pad(c, (0, n - len(c)), mode="edge") for c in arrays])


def mean_band(curves: np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray,
                                                                      np.ndarray]:
    """Per column of ``curves`` (runs, generations): the mean and its t interval (the mean
    itself with a single run), by the t interval the sweep tables use."""
    return t_interval(curves, confidence)
