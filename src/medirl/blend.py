"""The constant-velocity blend weight fitted on a run's validation windows (``cv_blend: fit``; no torch).

A blended variant's deterministic forecast is ``(1 - w) · m + w · c`` at every future step,
``m`` the policy's forecast and ``c`` constant velocity (:mod:`medirl.predict`,
``PredictConfig.cv_blend``). With ``cv_blend: fit`` each run chooses ``w`` itself, after
training and before any test window is forecast, by this rule:

- **forecast**: the trained model forecasts the run's validation windows once, unblended
  (``cv_blend = 0``, every other setting the variant's own, the run's seed);
- **candidates**: the weights of :data:`GRID`, 0, 0.05, ..., 1;
- **criterion**: the mean over the validation windows of the ADE of the blend at that weight.
  The blend is linear in ``w``, so that one forecast and constant velocity give every
  candidate's ADE (:func:`blend_ades`);
- **choice**: the weight with the lowest validation ADE; where several share it, the smallest
  of them (:func:`choose_weight`).

The weight, the grid and the validation ADE of every grid point are the run's
:class:`BlendFit`, stored in its record (``model.json``, :attr:`medirl.record.RunRecord.cv_blend_fit`);
the test forecast reads the weight from there (:attr:`medirl.record.RunRecord.forecast_variant`).
The forecast of the validation windows is :func:`medirl.scoring.fit_forecast_settings`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from medirl.baselines import constant_velocity
from medirl.metrics import ade
from medirl.settings import HORIZON

__all__ = ["GRID", "BlendFit", "blend_ades", "choose_weight", "fit_blend"]

GRID = tuple(i / 20 for i in range(21))
"""The candidate weights of ``cv_blend: fit``: 0, 0.05, ..., 1 (ascending)."""


@dataclass(frozen=True)
class BlendFit:
    """A run's fitted blend weight and the validation numbers that chose it (module docstring)."""

    weight: float
    """The chosen weight ``w`` of constant velocity: the grid point of lowest validation ADE (ties: the smallest)."""
    grid: tuple[float, ...]
    """The candidate weights, ascending (:data:`GRID` when the run fitted)."""
    val_ade: tuple[float, ...]
    """Mean validation ADE (m) of the blend at each weight of :attr:`grid`, in its order."""
    n_val: int
    """Validation windows forecast."""
    seconds: float
    """Wall seconds of the validation forecast and the fit."""


def blend_ades(policy: np.ndarray, cv: np.ndarray, truth: np.ndarray,
               grid: tuple[float, ...] = GRID) -> np.ndarray:
    """Mean ADE over the windows of ``(1 - w) · policy + w · cv`` for each ``w`` of ``grid``, shape ``(len(grid),)``.

    ``policy``, ``cv``: ``(N, T, 2)`` forecasts in metres; ``truth``: ``(N, T, >= 2)`` (x, y scored), N >= 1.
    """
    if len(policy) == 0:
        raise ValueError("blend_ades: no windows to fit the blend weight on")
    return np.array([float(ade((1.0 - w) * policy + w * cv, truth).mean()) for w in grid])


def choose_weight(ades: np.ndarray, grid: tuple[float, ...] = GRID) -> float:
    """The weight of ``grid`` (ascending) whose ADE in ``ades`` is lowest; of equal ones, the smallest weight."""
    ades = np.asarray(ades, dtype=float)
    if ades.shape != (len(grid),) or not np.isfinite(ades).all():
        raise ValueError(f"choose_weight: need one finite ADE per grid weight ({len(grid)}), got {ades}")
    return float(grid[int(np.argmin(ades))])  # argmin: the first of equal minima, the smallest weight


def fit_blend(policy: np.ndarray, obs: np.ndarray, truth: np.ndarray, seconds: float = 0.0) -> BlendFit:
    """:class:`BlendFit` of the unblended forecast ``policy`` ``(N, T, 2)`` of windows whose observed
    positions are ``obs`` and futures ``truth`` (constant velocity is :func:`medirl.baselines.constant_velocity`
    of ``obs``, as the blended forecast uses it); ``seconds`` is stored as the fit's time."""
    ades = blend_ades(policy, constant_velocity(obs, HORIZON), truth)
    return BlendFit(weight=choose_weight(ades), grid=GRID, val_ade=tuple(float(a) for a in ades),
                    n_val=len(policy), seconds=float(seconds))
