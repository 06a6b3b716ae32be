"""Baselines on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from factories import make_windows
from medirl.baselines import constant_velocity, cv_sampled, fit_cv_noise, linear_fit
from medirl.study import BASELINES


def test_constant_velocity_extrapolates_last_displacement():
    # accelerating walker: the forecast uses only the last step (2, -1)
    obs = np.array([[[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [6, 1], [8, 0]]], dtype=float)
    pred = constant_velocity(obs, horizon=3)
    np.testing.assert_array_equal(pred, [[[10, -1], [12, -2], [14, -3]]])


def test_constant_velocity_ignores_z_and_returns_xy():
    obs = np.zeros((2, 8, 3))
    obs[..., 0] = np.arange(8) * 0.5
    obs[..., 2] = 1.8
    pred = constant_velocity(obs)
    assert pred.shape == (2, 12, 2)
    np.testing.assert_allclose(pred[0, :, 0], 3.5 + 0.5 * np.arange(1, 13))


def test_linear_fit_exact_on_a_line_and_least_squares_otherwise():
    t = np.arange(8.0)
    line = np.stack([1 + 0.4 * t, -2 + 0.1 * t], -1)[None]
    np.testing.assert_allclose(linear_fit(line, 12)[0, :, 0], 1 + 0.4 * np.arange(8, 20))
    # hand case: y = 0,0,0,0,0,0,0,8 -> slope 8*(7-3.5)/42 = 2/3, mean 1 -> y(8) = 1 + 2/3*4.5 = 4
    obs = np.zeros((1, 8, 2))
    obs[0, 7, 1] = 8
    assert linear_fit(obs, 1)[0, 0, 1] == pytest.approx(4.0)


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (3, 8, 2), elements=st.floats(-50, 50)))
def test_linear_fit_matches_polyfit(obs):
    pred = linear_fit(obs, 12)
    t = np.arange(8)
    for i in range(3):
        for d in range(2):
            coef = np.polyfit(t, obs[i, :, d], 1)
            np.testing.assert_allclose(pred[i, :, d], np.polyval(coef, np.arange(8, 20)), atol=1e-7)


def test_registry_and_shape_errors():
    assert {name: b.forecast for name, b in BASELINES.items()} == {
        "cv": constant_velocity, "linear": linear_fit, "cv_sampled": constant_velocity}
    assert [name for name, b in BASELINES.items() if b.sample is not None] == ["cv_sampled"]
    with pytest.raises(ValueError, match="obs must be"):
        constant_velocity(np.zeros((8, 2)))


def _straight_walkers(rng, n, heading_sd, speed_sd):
    """Windows walking straight at 1 m/step along +x, whose futures turn by a N(0, heading_sd)
    angle and change speed by a log-normal(speed_sd) factor: cv_sampled's own model."""
    obs = np.stack([np.arange(8.0), np.zeros(8)], axis=-1)[None].repeat(n, axis=0)
    theta = rng.normal(0, heading_sd, n)
    factor = np.exp(rng.normal(0, speed_sd, n))
    t = np.arange(1, 13)
    step = np.stack([np.cos(theta), np.sin(theta)], axis=-1) * factor[:, None]
    fut = obs[:, -1, None, :] + t[None, :, None] * step[:, None, :]
    return obs, fut


def test_fit_cv_noise_recovers_the_generating_noise_levels():
    obs, fut = _straight_walkers(np.random.default_rng(0), 4000, np.deg2rad(15), 0.25)
    noise = fit_cv_noise(obs, fut)
    assert np.rad2deg(noise.heading_sd) == pytest.approx(15, rel=0.05)
    assert noise.speed_sd == pytest.approx(0.25, rel=0.05)
    with pytest.raises(ValueError, match="moving training windows"):
        fit_cv_noise(np.zeros((3, 8, 2)), np.zeros((3, 12, 2)))


def test_cv_sampled_is_fitted_on_the_training_windows_only_and_seeded():
    rng = np.random.default_rng(1)
    calm = make_windows(list(np.concatenate(_straight_walkers(rng, 300, np.deg2rad(5), 0.05), axis=1)))
    wild = make_windows(list(np.concatenate(_straight_walkers(rng, 300, np.deg2rad(40), 0.5), axis=1)))
    samples, noise = cv_sampled(calm, wild, n_samples=5, draws=50, reduction="kmeans", seed=3)
    assert samples.shape == (300, 5, 12, 2)
    # The noise comes from the training set (calm), whatever the test set (wild) looks like.
    assert noise == fit_cv_noise(calm.obs, calm.fut)
    assert np.rad2deg(noise.heading_sd) < 8
    again, _ = cv_sampled(calm, wild, n_samples=5, draws=50, reduction="kmeans", seed=3)
    np.testing.assert_array_equal(samples, again)
    other, _ = cv_sampled(calm, wild, n_samples=5, draws=50, reduction="kmeans", seed=4)
    assert not np.array_equal(samples, other)
    # The first of the K is the deterministic forecast: constant velocity.
    np.testing.assert_allclose(samples[:, 0], constant_velocity(wild.obs))
