"""Baselines on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from medirl.baselines import constant_velocity, linear_fit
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
    assert {name: b.forecast for name, b in BASELINES.items()} == {"cv": constant_velocity, "linear": linear_fit}
    with pytest.raises(ValueError, match="obs must be"):
        constant_velocity(np.zeros((8, 2)))
