"""Statistics of the ablation study: the bootstrap, the paired tests, Holm's adjustment and effect sizes.

Plain numpy / scipy on per-window values, nothing of the study's files (those are
:mod:`medirl.aggregate`, which builds ``summary.csv`` with these):

* :func:`hierarchical_bootstrap` (seeds, then windows within a seed) of the mean of seed
  means (:func:`seed_mean`), read as :func:`percentile_ci` intervals;
* paired tests of per-window differences: the Wilcoxon signed-rank p (:func:`wilcoxon_p`),
  a sign-flip permutation p (:func:`sign_flip_p`), Holm's step-down adjustment (:func:`holm`);
* effect sizes: Cohen's d_z (:func:`cohens_dz`), the matched-pairs rank-biserial
  correlation (:func:`rank_biserial`); the reading of a CI (:func:`direction`) and what a
  seed count can show (:func:`seed_count_note`).

Sign convention everywhere: a difference is ``method - reference`` in metres, so a
negative difference means the method has the *lower* error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats as sps

# Rows of one bootstrap chunk times windows: bounds the (rows, windows) count matrix to
# about 32 MB of float64 whatever the number of windows (univ has 24 334 per seed).
_CHUNK_CELLS = 1 << 22


def hierarchical_bootstrap(groups: Sequence[np.ndarray], n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Two-level bootstrap of the mean of seed means; returns replicates of shape (n_boot, K).

    ``groups[s]`` is the (n_s, K) matrix of seed s (rows = windows, columns = quantities
    that share those windows). One replicate draws S seeds with replacement, then, for
    every drawn seed independently, n_s windows with replacement, and averages the S
    resampled window means -- the estimator of :func:`seed_mean` applied to the
    resample. All K columns use the same draws, so the replicate of a difference of two
    columns is the paired bootstrap of that difference.

    Vectorised: each (replicate, slot) row of a seed becomes a row of window counts
    (``bincount`` of the draws) and its means are one matrix product with the seed's
    values, in chunks that bound memory.
    """
    S = len(groups)
    if S == 0:
        raise ValueError("hierarchical_bootstrap needs at least one seed")
    K = groups[0].shape[1]
    seed_draw = rng.integers(0, S, size=(n_boot, S))
    total = np.zeros((n_boot, K))
    for s, values in enumerate(groups):
        values = np.asarray(values, dtype=float)
        n = values.shape[0]
        if values.ndim != 2 or values.shape[1] != K or n == 0:
            raise ValueError(f"seed {s}: values must be a non-empty (n, {K}) matrix, got {values.shape}")
        # Centre before the float32 product so rounding scales with the spread, not the level.
        centre = values.mean(axis=0)
        values32 = (values - centre).astype(np.float32)
        replicate = np.nonzero(seed_draw == s)[0]  # one entry per (replicate, slot) drawing seed s
        step = max(1, _CHUNK_CELLS // n)
        for start in range(0, replicate.size, step):
            rows = replicate[start : start + step]
            m = rows.size
            draws = rng.integers(0, n, size=(m, n)) + (np.arange(m) * n)[:, None]
            counts = np.bincount(draws.ravel(), minlength=m * n).reshape(m, n).astype(np.float32)
            # float32 product: counts are small integers (exact) and the replicate means
            # only feed percentiles printed to 3 decimals; the point estimate stays float64.
            # Counts sum to n, so mean = centre + counts @ (values - centre) / n.
            # add.at: the same replicate can draw seed s in several slots.
            np.add.at(total, rows, (counts @ values32) / n + centre)
    return total / S


def seed_mean(groups: Sequence[np.ndarray]) -> np.ndarray:
    """Mean over seeds of the per-seed window mean (each seed weighted equally), shape (K,)."""
    return np.mean([np.asarray(g, dtype=float).mean(axis=0) for g in groups], axis=0)


def percentile_ci(replicates: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Percentile bootstrap interval per column: the (1-level)/2 and (1+level)/2 quantiles."""
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(replicates, [alpha, 1.0 - alpha], axis=0)
    return lo, hi


def wilcoxon_p(d: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p of paired differences (zeros dropped, Wilcoxon 1945).

    All-zero differences carry no evidence of a shift: p = 1.
    """
    d = np.asarray(d, dtype=float)
    if not np.any(d != 0):
        return 1.0
    return float(sps.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def sign_flip_p(D: np.ndarray, n_perm: int, rng: np.random.Generator) -> np.ndarray:
    """Two-sided sign-flip permutation p of the mean paired difference, per column of D (n, K).

    Under H0 (differences symmetric about 0) every sign pattern is equally likely;
    p = (1 + #{|mean(sign * d)| >= |mean(d)|}) / (n_perm + 1) (Phipson & Smyth 2010),
    so p is never 0. One sign matrix serves every column (chunked matrix products).
    """
    D = np.asarray(D, dtype=float)
    n, K = D.shape
    if n_perm == 0:
        return np.full(K, np.nan)
    observed = np.abs(D.mean(axis=0))
    # A relative tolerance (float32 products) so that flips reproducing |mean| up to
    # rounding count as ties.
    threshold = observed * (1 - 1e-5)
    exceed = np.zeros(K)
    D32 = D.astype(np.float32)
    step = max(1, _CHUNK_CELLS // n)
    for start in range(0, n_perm, step):
        m = min(step, n_perm - start)
        # One random byte gives 8 signs: 8x fewer draws than one integer per sign.
        bits = np.unpackbits(rng.integers(0, 256, size=(m, (n + 7) // 8), dtype=np.uint8), axis=1)[:, :n]
        signs = bits.astype(np.float32) * 2.0 - 1.0
        exceed += (np.abs(signs @ D32 / n) >= threshold).sum(axis=0)
    return (1.0 + exceed) / (n_perm + 1.0)


def cohens_dz(d: np.ndarray) -> float:
    """Cohen's d_z = mean(d) / sd(d) (sample sd, ddof=1) of paired differences; NaN if sd = 0."""
    d = np.asarray(d, dtype=float)
    if d.size < 2:
        return math.nan
    sd = d.std(ddof=1)
    return float(d.mean() / sd) if sd > 0 else math.nan


def rank_biserial(d: np.ndarray) -> float:
    """Matched-pairs rank-biserial correlation r = (R+ - R-) / (R+ + R-) (Kerby 2014).

    R+ / R- are the sums of the ranks of |d| over the positive / negative non-zero
    differences; r in [-1, 1], positive when the method's errors are mostly larger.
    """
    d = np.asarray(d, dtype=float)
    d = d[d != 0]
    if d.size == 0:
        return 0.0
    ranks = sps.rankdata(np.abs(d))
    r_plus, r_minus = ranks[d > 0].sum(), ranks[d < 0].sum()
    return float((r_plus - r_minus) / (r_plus + r_minus))


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm (1979) step-down adjusted p-values; NaN entries stay NaN and do not count in m.

    Sorted ascending p_(1..m): adj_(i) = max_{j<=i} min(1, (m - j + 1) p_(j)).
    """
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out


def direction(lo: float, hi: float) -> str:
    """Reading of a CI of ``method - reference``: 'lower' / 'higher' error, or 'inconclusive'."""
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "n/a"
    if hi < 0:
        return "lower"
    if lo > 0:
        return "higher"
    return "inconclusive"


def min_exact_p_over_seeds(n_seeds: int) -> float:
    """Smallest two-sided p of an exact paired test (sign / signed-rank) over n seed pairs: 2 / 2**n."""
    return min(1.0, 2.0 / 2.0**n_seeds)


def seed_count_note(n_seeds: int, ci_level: float = 0.95, where: str = "This study") -> str:
    """A plain-language statement of what ``n_seeds`` seeds can and cannot show (``where``: what trained them)."""
    pmin = min_exact_p_over_seeds(n_seeds)
    reach = (
        f"can never reach p < 0.05 (its smallest two-sided p is 2/2^{n_seeds} = {pmin:.4g})"
        if pmin >= 0.05
        else f"can reach at best p = 2/2^{n_seeds} = {pmin:.4g} (two-sided)"
    )
    return (
        f"{where} trained {n_seeds} seed(s) per variant. An exact paired test over the "
        f"{n_seeds} per-seed means {reach}, so the tests pair individual test windows "
        "(same seed, same window) instead. Those window-level p-values treat windows as "
        "independent and ignore how much a result changes when the network is retrained "
        "with another seed, so they overstate the evidence. The primary evidence is "
        f"therefore the {ci_level:.0%} confidence interval of the paired difference from the "
        "hierarchical bootstrap, which resamples seeds and then windows within a seed; with "
        f"only {n_seeds} seeds its seed level draws from {n_seeds} values, so even that "
        "interval is rough, and a difference whose interval includes 0 is reported as "
        "inconclusive, not as 'no effect'."
    )
