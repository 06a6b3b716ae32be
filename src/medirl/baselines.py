"""Baseline forecasters, vectorised over windows, on x, y only.

Both are scored on the very windows the learned models are scored on; their method
names (and the list of baselines a study runs) are :data:`medirl.study.BASELINES`.
"""

from __future__ import annotations

import numpy as np


def constant_velocity(obs: np.ndarray, horizon: int = 12) -> np.ndarray:
    """Constant velocity: extrapolate the last observed displacement.

    ``pred[t] = obs[-1] + t · (obs[-1] − obs[-2])`` for t = 1..horizon. With the
    Social-GAN windows this reproduces the constant-velocity numbers measured on
    the shared ETH/UCY files (mean ADE/FDE 0.520/1.141 m).

    obs: (N, T_obs, D≥2) -> (N, horizon, 2).
    """
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    if xy.ndim != 3 or xy.shape[1] < 2:
        raise ValueError(f"constant_velocity: obs must be (N, T>=2, D), got shape {np.shape(obs)}")
    step = xy[:, -1] - xy[:, -2]
    t = np.arange(1, horizon + 1, dtype=np.float64)
    return xy[:, -1, None, :] + t[None, :, None] * step[:, None, :]


def linear_fit(obs: np.ndarray, horizon: int = 12) -> np.ndarray:
    """Linear least squares: per window and axis fit ``p(t) = a + b t`` to the observed points, extrapolate.

    Observed samples sit at t = 0..T_obs−1 (in steps); the forecast is the line at
    t = T_obs..T_obs+horizon−1. The closed form (shared design matrix, one solve
    for all windows) is ``b = Σ(t−t̄)(p−p̄) / Σ(t−t̄)²``, ``a = p̄ − b t̄``.

    obs: (N, T_obs, D≥2) -> (N, horizon, 2).
    """
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    if xy.ndim != 3 or xy.shape[1] < 2:
        raise ValueError(f"linear_fit: obs must be (N, T>=2, D), got shape {np.shape(obs)}")
    n_obs = xy.shape[1]
    t = np.arange(n_obs, dtype=np.float64)
    tc = t - t.mean()
    mean = xy.mean(axis=1)  # (N, 2)
    slope = np.einsum("t,ntd->nd", tc, xy - mean[:, None, :]) / (tc @ tc)
    t_fut = np.arange(n_obs, n_obs + horizon, dtype=np.float64) - t.mean()
    return mean[:, None, :] + t_fut[None, :, None] * slope[:, None, :]
