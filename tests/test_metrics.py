"""Metrics on hand-computed cases and against numpy.polyfit (the Social-GAN poly_fit definition)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from medirl.metrics import (COLUMNS, NONLINEAR_THRESHOLD, ade, best_of_k, fde, nonlinear, per_window_errors,
                            quadratic_residual, summarise)


def test_ade_fde_hand_case():
    fut = np.zeros((1, 12, 2))
    pred = np.zeros((1, 12, 2))
    pred[0, :, 0] = 3.0
    pred[0, :, 1] = 4.0  # error 5 at every step
    pred[0, -1] = [6.0, 8.0]  # error 10 at the end
    assert ade(pred, fut)[0] == pytest.approx((11 * 5 + 10) / 12)
    assert fde(pred, fut)[0] == pytest.approx(10.0)


def socialgan_poly_fit(traj: np.ndarray) -> float:
    """Social-GAN's definition: residuals of polyfit(t, p, 2, full=True), summed over x and y."""
    t = np.linspace(0, 11, 12)
    return float(np.polyfit(t, traj[:, 0], 2, full=True)[1][0] + np.polyfit(t, traj[:, 1], 2, full=True)[1][0])


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, (4, 12, 2), elements=st.floats(-20, 20)))
def test_quadratic_residual_equals_polyfit_residuals(fut):
    want = [socialgan_poly_fit(f) for f in fut]
    np.testing.assert_allclose(quadratic_residual(fut), want, rtol=1e-6, atol=1e-8)


def test_nonlinear_flag_threshold():
    t = np.arange(12.0)
    parabola = np.stack([t, 0.05 * t ** 2], -1)  # exactly quadratic: residual 0 -> linear
    bump = parabola.copy()
    bump[5, 1] += 0.1  # one 0.1 m kink: residual well above 0.002
    tiny = parabola.copy()
    tiny[5, 1] += 0.01  # residual ~ 1e-4 < 0.002
    flags = nonlinear(np.stack([parabola, bump, tiny]))
    assert flags.tolist() == [False, True, False]
    assert NONLINEAR_THRESHOLD == 0.002


def test_best_of_k_takes_each_minimum_separately():
    fut = np.zeros((1, 12, 2))
    s = np.zeros((1, 2, 12, 2))
    s[0, 0, :, 0] = 1.0  # ADE 1, FDE 1
    s[0, 1, :-1, 0] = 2.0  # ADE 22/12, FDE 0
    a, f = best_of_k(s, fut)
    assert a[0] == pytest.approx(1.0) and f[0] == pytest.approx(0.0)


def test_best_of_k_is_a_per_agent_minimum():
    """Each window takes its own best sample, as the report's best-of-K label says (Trajectron++'s convention);
    a joint minimum, one sample index for every window of a scene, would leave one of these 1 m off."""
    fut = np.zeros((2, 12, 2))
    samples = np.zeros((2, 2, 12, 2))
    samples[0, 1] += 1.0  # window 0: sample 0 exact, sample 1 off by 1 m
    samples[1, 0] += 1.0  # window 1: the other way round
    ade_best, fde_best = best_of_k(samples, fut)
    np.testing.assert_array_equal(ade_best, [0.0, 0.0])
    np.testing.assert_array_equal(fde_best, [0.0, 0.0])


def test_per_window_errors_and_summarise():
    t = np.arange(12.0)
    fut = np.stack([np.stack([t, 0 * t], -1), np.stack([t, 0.05 * t ** 2], -1)])
    fut[1, 5, 1] += 0.2  # window 1 is non-linear
    pred = fut.copy()
    pred[0] += [0.0, 1.0]  # window 0 off by 1 m everywhere
    pred[1, :, 0] += 2.0  # window 1 off by 2 m everywhere
    samples = np.stack([pred, fut], axis=1)  # second sample is perfect
    raw = np.stack([pred, pred + [0.0, 3.0]], axis=1)  # raw draws: the best is the deterministic error
    df = per_window_errors(pred, np.concatenate([fut, np.ones((2, 12, 1))], -1), samples=samples,
                           move_accuracy=np.array([0.5, 1.0]), window_id=np.array(["a", "b"]), raw_samples=raw,
                           kde_nll=np.array([1.0, 3.0]))
    assert list(df.columns) == COLUMNS
    assert df["window_id"].tolist() == ["a", "b"] and df["nonlinear"].tolist() == [False, True]
    np.testing.assert_allclose(df["ade"], [1.0, 2.0])
    np.testing.assert_allclose(df["ade_best20"], [0.0, 0.0])
    np.testing.assert_allclose(df["ade_best20_raw"], [1.0, 2.0])
    s = summarise(df)
    assert s == pytest.approx({"n_windows": 2, "ade": 1.5, "fde": 1.5, "nl_ade": 2.0, "nl_fraction": 0.5,
                               "ade_best20": 0.0, "fde_best20": 0.0, "ade_best20_raw": 1.5, "fde_best20_raw": 1.5,
                               "kde_nll": 2.0, "accuracy": 0.75})


def test_baseline_rows_have_nan_sample_columns():
    fut = np.zeros((3, 12, 2))
    s = summarise(per_window_errors(fut + 1.0, fut))
    assert s["ade"] == pytest.approx(math.sqrt(2)) and s["nl_fraction"] == 0.0
    assert all(math.isnan(s[k]) for k in ("nl_ade", "ade_best20", "fde_best20", "ade_best20_raw", "fde_best20_raw",
                                          "kde_nll", "accuracy"))


def test_shape_errors():
    with pytest.raises(ValueError, match="pred_mean .* and fut .* differ"):
        per_window_errors(np.zeros((2, 12, 2)), np.zeros((3, 12, 2)))
    with pytest.raises(ValueError, match="samples must be"):
        per_window_errors(np.zeros((2, 12, 2)), np.zeros((2, 12, 2)), samples=np.zeros((2, 20, 8, 2)))
    with pytest.raises(ValueError, match="no windows"):
        summarise(per_window_errors(np.zeros((0, 12, 2)), np.zeros((0, 12, 2))))
