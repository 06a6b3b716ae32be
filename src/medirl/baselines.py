"""Baseline forecasters, vectorised over windows, on x, y only.

Both are scored on the very windows the learned models are scored on; their method
names (and the list of baselines a study runs) are :data:`medirl.study.BASELINES`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from medirl.data.windows import Windows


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


MIN_STEP = 0.05
"""Metres per step below which a window tells nothing about heading or speed noise (standing)."""
RATIO_CLIP = np.log(4.0)
"""|log speed ratio| clip in the noise fit: a pedestrian who stops or sprints is one draw, not a scale."""


@dataclass(frozen=True)
class CVNoise:
    """Noise levels of the stochastic constant-velocity baseline ``cv_sampled``."""

    heading_sd: float
    """Standard deviation (rad) of the heading offset, one draw per sampled trajectory."""
    speed_sd: float
    """Standard deviation of the log speed factor (log-normal, median 1), one draw per trajectory."""


def endpoint_noise(obs: np.ndarray, fut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window, the heading offset (rad) and log speed ratio that put constant velocity
    exactly on the observed endpoint: ``angle(fut_H - p_0) - angle(v)`` and
    ``log(|fut_H - p_0| / (H |v|))``, with ``v = p_0 - p_{-1}``. Windows whose last step or
    whose whole future displacement is shorter than :data:`MIN_STEP` (per step) give NaN."""
    xy, f = np.asarray(obs, dtype=np.float64)[..., :2], np.asarray(fut, dtype=np.float64)[..., :2]
    horizon = f.shape[1]
    v = xy[:, -1] - xy[:, -2]
    d = f[:, -1] - xy[:, -1]
    speed, travelled = np.linalg.norm(v, axis=1), np.linalg.norm(d, axis=1)
    valid = (speed >= MIN_STEP) & (travelled >= MIN_STEP * horizon)
    offset = np.arctan2(v[:, 0] * d[:, 1] - v[:, 1] * d[:, 0], (v * d).sum(axis=1))
    ratio = np.log(np.where(valid, travelled, 1.0) / np.where(valid, horizon * speed, 1.0))
    return np.where(valid, offset, np.nan), np.where(valid, ratio, np.nan)


def fit_cv_noise(train_obs: np.ndarray, train_fut: np.ndarray) -> CVNoise:
    """Maximum-likelihood noise levels of ``cv_sampled`` from *training* windows.

    Under the model the endpoint of a draw is ``p_0 + H s R(theta) v`` with
    ``theta ~ N(0, heading_sd^2)`` and ``log s ~ N(0, speed_sd^2)``, so each training
    window's endpoint determines its ``(theta, log s)`` (:func:`endpoint_noise`) and the
    zero-mean Gaussian MLE of each is the root mean square over the windows. Standing
    pedestrians are left out (they carry no heading) and ``|log s|`` is clipped at
    :data:`RATIO_CLIP` so a few stops or track glitches cannot set the scale.
    """
    offset, ratio = endpoint_noise(train_obs, train_fut)
    valid = np.isfinite(offset)
    if valid.sum() < 2:
        raise ValueError(f"fit_cv_noise: {int(valid.sum())} moving training windows, need at least 2")
    heading_sd = float(np.sqrt(np.mean(offset[valid] ** 2)))
    speed_sd = float(np.sqrt(np.mean(np.clip(ratio[valid], -RATIO_CLIP, RATIO_CLIP) ** 2)))
    return CVNoise(heading_sd=heading_sd, speed_sd=speed_sd)


def cv_sampled_draws(obs: np.ndarray, noise: CVNoise, n_draws: int, seed: int, horizon: int = 12) -> np.ndarray:
    """``(N, n_draws, horizon, 2)`` constant-velocity trajectories, each with its own heading offset
    ``N(0, heading_sd^2)`` and log-normal speed factor ``exp(N(0, speed_sd^2))``, from ``seed``."""
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    v = xy[:, -1] - xy[:, -2]
    rng = np.random.default_rng(seed)
    theta = rng.normal(0.0, noise.heading_sd, (len(xy), n_draws))
    factor = np.exp(rng.normal(0.0, noise.speed_sd, (len(xy), n_draws)))
    cos, sin = np.cos(theta) * factor, np.sin(theta) * factor
    velocity = np.stack([cos * v[:, None, 0] - sin * v[:, None, 1], sin * v[:, None, 0] + cos * v[:, None, 1]], axis=-1)
    t = np.arange(1, horizon + 1, dtype=np.float64)
    return xy[:, -1, None, None, :] + t[None, None, :, None] * velocity[:, :, None, :]


def cv_sampled(train: "Windows", test: "Windows", n_samples: int, draws: int, reduction: str,
               seed: int) -> tuple[np.ndarray, CVNoise]:
    """Best-of-K samples ``(N, n_samples, H, 2)`` of the stochastic constant-velocity baseline.

    The noise levels are fitted on ``train`` only (:func:`fit_cv_noise`); ``draws`` noisy CV
    trajectories per test window go through the same reduction as the MEDIRL variants'
    rollouts (:func:`medirl.sampling.reduce_samples`, with constant velocity as the
    deterministic forecast), so a best-of-K comparison compares models, not samplers.
    """
    # Imported here, not at the top: medirl.study imports this module to build the DAG and
    # must not pay for torch (which medirl.sampling uses) on every Snakemake start.
    from medirl.sampling import reduce_samples

    noise = fit_cv_noise(train.obs, train.fut)
    horizon = test.fut.shape[1]
    trajectories = cv_sampled_draws(test.obs, noise, draws, seed, horizon)
    return reduce_samples(trajectories, constant_velocity(test.obs, horizon), n_samples, reduction), noise
