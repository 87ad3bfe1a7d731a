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

#: Vargha and Delaney's thresholds on max(A, 1 - A) for small, medium and large effects.
A12_THRESHOLDS = ((0.71, "large"), (0.64, "medium"), (0.56, "small"))


def _sample(x: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).ravel()
    return a[np.isfinite(a)]


def bootstrap_ci(x: Sequence[float] | np.ndarray, confidence: float = 0.95,
                 n_resamples: int = 9999, seed: int = 0,
                 method: str = "percentile") -> tuple[float, float]:
    """The ``confidence`` bootstrap interval of the mean of ``x`` (NaNs left out).

    One value (or all values equal) has no spread to resample: its interval is the value
    itself. No values give ``(nan, nan)``. ``method`` is scipy's: "percentile" or "BCa".
    """
    a = _sample(x)
    if len(a) == 0:
        return math.nan, math.nan
    if len(a) == 1 or np.all(a == a[0]):
        return float(a[0]), float(a[0])
    from scipy import stats

    with warnings.catch_warnings():
        # BCa warns (and gives NaN) on degenerate resamples of tiny samples; the
        # percentile interval below is what is reported then.
        warnings.simplefilter("ignore")
        res = stats.bootstrap((a,), np.mean, n_resamples=n_resamples,
                              confidence_level=confidence, method=method,
                              rng=np.random.default_rng(seed))
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)) and method != "percentile":
        return bootstrap_ci(a, confidence, n_resamples, seed, "percentile")
    return lo, hi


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


def mann_whitney_holm(samples: Mapping[str, Sequence[float] | np.ndarray]) -> list[Comparison]:
    """Every pair of ``samples`` (in their order): the two-sided Mann-Whitney U test, its
    Holm-corrected p-value over all the pairs and the Vargha-Delaney A12.

    A pair whose values are all equal has p = 1 (nothing to tell apart) rather than
    scipy's NaN; a pair where a side has no values is no test: its p-values are NaN and it
    is not counted in the correction.
    """
    from scipy import stats

    pairs = list(itertools.combinations(samples, 2))
    raw: list[tuple[float, float]] = []
    for ka, kb in pairs:
        a, b = _sample(samples[ka]), _sample(samples[kb])
        if len(a) == 0 or len(b) == 0:
            raw.append((math.nan, math.nan))
            continue
        if np.all(np.concatenate([a, b]) == a[0]):
            raw.append((len(a) * len(b) / 2.0, 1.0))
            continue
        res = stats.mannwhitneyu(a, b, alternative="two-sided")
        raw.append((float(res.statistic), float(res.pvalue)))
    p_raw = np.array([p for _, p in raw], dtype=np.float64)
    tested = np.isfinite(p_raw)
    adjusted = np.full(len(raw), math.nan)
    adjusted[tested] = holm(p_raw[tested])
    out = []
    for (ka, kb), (u, p), ph in zip(pairs, raw, adjusted, strict=True):
        a12 = vargha_delaney_a(samples[ka], samples[kb])
        out.append(Comparison(ka, kb, u, p, float(ph), a12, a12_magnitude(a12)))
    return out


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
    itself with a single run)."""
    mean = curves.mean(axis=0)
    n = curves.shape[0]
    if n < 2:
        return mean, mean.copy(), mean.copy()
    from scipy import stats

    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * curves.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half
