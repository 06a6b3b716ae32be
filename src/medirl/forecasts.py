"""What a forecaster returns (:class:`Forecast`): a model's (:func:`medirl.predict.forecast`) or a baseline's
(:func:`medirl.scoring.baseline_forecast`).

Its own module, free of torch, so that a deterministic baseline's job (constant velocity, the
line fit) scores without importing torch, which is most of such a job's time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Forecast"]


@dataclass(frozen=True)
class Forecast:
    """Forecasts for N windows, world metres (x, y)."""

    mean: np.ndarray
    """float64 (N, 12, 2) deterministic forecast (``PredictConfig.timing``)."""
    samples: np.ndarray | None
    """float64 (N, K, 12, 2) sampled forecasts (``PredictConfig.reduction`` of the draws); None for a
    deterministic baseline (:mod:`medirl.scoring`)."""
    raw_samples: np.ndarray | None
    """float64 (N, K, 12, 2) the first K draws as drawn (no reduction); None like ``samples``."""
    kde_nll: np.ndarray
    """float64 (N,) KDE-NLL of the true future under ``kde_samples`` draws (:func:`medirl.kde.kde_nll`)."""
    move_accuracy: np.ndarray
    """float64 (N,) next-move accuracy along the demonstrated path."""
