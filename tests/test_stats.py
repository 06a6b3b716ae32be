"""The statistics (medirl.stats) on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from medirl import stats


def test_holm_known_values():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4 = 0.02, x3 = 0.03, x2 = 0.06, x1 = 0.04 -> running max 0.06
    adj = stats.holm([0.01, 0.04, 0.03, 0.005])
    assert np.allclose(adj, [0.03, 0.06, 0.06, 0.02])
    assert np.allclose(stats.holm([0.5, 0.9]), [1.0, 1.0])  # capped at 1
    out = stats.holm([0.02, np.nan, 0.01])  # NaN neither adjusted nor counted in m
    assert np.isnan(out[1]) and np.allclose(out[[0, 2]], [0.02, 0.02])


def test_effect_sizes_hand_computed():
    d = np.array([1.0, 2.0, 3.0, -1.0])
    assert stats.cohens_dz(d) == pytest.approx(1.25 / np.std(d, ddof=1))
    # |d| ranks: 1 -> 1.5, 2 -> 3, 3 -> 4, -1 -> 1.5; R+ = 8.5, R- = 1.5 -> r = 7 / 10
    assert stats.rank_biserial(d) == pytest.approx(0.7)
    assert stats.rank_biserial(-d) == pytest.approx(-0.7)
    assert stats.rank_biserial(np.zeros(3)) == 0.0
    assert np.isnan(stats.cohens_dz(np.ones(5)))


def test_paired_tests_sign_and_agreement():
    rng = np.random.default_rng(1)
    d = rng.normal(0.5, 1.0, 200)
    p = stats.wilcoxon_p(d)
    assert p < 1e-3 and p == pytest.approx(sps.wilcoxon(d).pvalue)
    assert stats.wilcoxon_p(-d) == pytest.approx(p)  # two-sided: symmetric in the sign
    assert stats.wilcoxon_p(np.zeros(10)) == 1.0
    perm = stats.sign_flip_p(np.stack([d, rng.normal(0, 1, 200)], axis=1), 999, np.random.default_rng(0))
    assert perm[0] == pytest.approx(1 / 1000)  # no flip beats a ~7-sigma mean
    assert perm[1] > 0.01
    # Exact enumeration for n = 3: flips of (1, 2, 3); |mean| >= 2 only for all-same signs -> p = 2/8.
    small = stats.sign_flip_p(np.array([[1.0], [2.0], [3.0]]), 20000, np.random.default_rng(0))
    assert small[0] == pytest.approx(0.25, abs=0.015)


def test_hierarchical_bootstrap_covers_and_is_deterministic():
    rng = np.random.default_rng(3)
    groups = [rng.normal(mu, 1.0, (400, 2)) for mu in (1.0, 1.2, 0.9)]
    reps = stats.hierarchical_bootstrap(groups, 1000, np.random.default_rng(42))
    again = stats.hierarchical_bootstrap(groups, 1000, np.random.default_rng(42))
    assert np.array_equal(reps, again)
    point = stats.seed_mean(groups)
    lo, hi = stats.percentile_ci(reps)
    assert np.all(lo < point) and np.all(point < hi)
    # Seed-to-seed spread dominates: the CI is wider than a windows-only CI of the pooled data.
    pooled = np.concatenate(groups)
    assert (hi - lo)[0] > 2 * 1.96 * pooled[:, 0].std() / np.sqrt(len(pooled)) * 2


def test_hierarchical_bootstrap_single_seed_matches_plain_bootstrap_spread():
    x = np.random.default_rng(5).exponential(1.0, (2000, 1))
    reps = stats.hierarchical_bootstrap([x], 2000, np.random.default_rng(0))
    assert reps.std() == pytest.approx(x.std() / np.sqrt(len(x)), rel=0.1)
    # A constant column has a degenerate bootstrap distribution.
    assert np.allclose(stats.hierarchical_bootstrap([np.full((10, 1), 2.5)], 100, np.random.default_rng(0)), 2.5)


def test_seed_count_note():
    assert stats.min_exact_p_over_seeds(3) == 0.25
    assert stats.min_exact_p_over_seeds(5) == 0.0625
    assert "can never reach p < 0.05" in stats.seed_count_note(5) and "0.0625" in stats.seed_count_note(5)
    assert "can reach at best p = 2/2^6 = 0.03125" in stats.seed_count_note(6)


def test_direction():
    assert stats.direction(-0.2, -0.1) == "lower"
    assert stats.direction(0.1, 0.2) == "higher"
    assert stats.direction(-0.1, 0.2) == "inconclusive"
    assert stats.direction(np.nan, 0.2) == "n/a"


def test_seed_count_note_names_what_trained_the_seeds():
    assert stats.seed_count_note(1, where="The benchmark subset").startswith("The benchmark subset trained 1 seed(s)")
    assert stats.seed_count_note(3).startswith("This study trained 3 seed(s)")
