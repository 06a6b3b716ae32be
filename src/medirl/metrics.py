"""Per-window forecast errors and their summary (x, y only; metres).

Definitions (reported in the HTML report):

- ADE: mean over the 12 future steps of the Euclidean error.
- FDE: Euclidean error at the last future step.
- Non-linear window (Social-GAN ``poly_fit``): fit a quadratic in t = 0..11 to the
  12 future positions, separately per axis, by least squares; the window is
  non-linear when the residual sum of squares of x plus that of y is ≥ 0.002 m²
  (the residuals ``numpy.polyfit(..., 2, full=True)`` returns, summed over axes).
- NL-ADE: ADE averaged over the non-linear windows (reported with the fraction of
  windows flagged, ``nl_fraction``: under this rule most futures are non-linear).
- best-of-K ADE / FDE over samples (N, K, 12, 2): the minimum over the K samples
  of each metric *separately* (the sample with the best ADE need not be the one
  with the best FDE), as Social-GAN's evaluation does. ``ade_best20`` / ``fde_best20``
  score the forecaster's configured reduction of its draws (``PredictConfig.reduction``,
  e.g. 200 draws clustered to 20), ``ade_best20_raw`` / ``fde_best20_raw`` its first K
  draws as drawn, from the same draws.
- KDE-NLL (``kde_nll``, nats): Trajectron++'s negative log-likelihood of the truth under
  a Gaussian KDE of the forecaster's draws per step (:mod:`medirl.kde`), mean over the
  12 steps per window; NaN for a deterministic forecaster.
- accuracy: passed through from the predictor — next-move accuracy on the lattice,
  the fraction of the 12 future steps at which the policy's most probable action,
  in the demonstration's state, equals the demonstrated action (DESIGN.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from medirl.data.windows import Windows
    from medirl.forecasts import Forecast

NONLINEAR_THRESHOLD = 0.002
"""Social-GAN threshold on the summed quadratic-fit residuals (m²)."""

COLUMNS = ["window_id", "ade", "fde", "nonlinear", "ade_best20", "fde_best20", "ade_best20_raw", "fde_best20_raw",
           "kde_nll", "accuracy"]
SAMPLED_COLUMNS = ("ade_best20", "fde_best20", "ade_best20_raw", "fde_best20_raw", "kde_nll")
"""The per-window columns only a stochastic forecaster has (NaN for the deterministic ones)."""


def _xy(a: np.ndarray, name: str, ndim: int) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != ndim or a.shape[-1] < 2:
        raise ValueError(f"{name}: expected {ndim} dimensions with x, y last, got shape {a.shape}")
    return a[..., :2]


def displacement(pred: np.ndarray, fut: np.ndarray) -> np.ndarray:
    """Euclidean error per step, (..., T, 2) x (..., T, 2) -> (..., T)."""
    return np.linalg.norm(pred - fut, axis=-1)


def ade(pred: np.ndarray, fut: np.ndarray) -> np.ndarray:
    """Average displacement error per window, (N, T, ≥2) -> (N,)."""
    return displacement(_xy(pred, "pred", 3), _xy(fut, "fut", 3)).mean(axis=-1)


def fde(pred: np.ndarray, fut: np.ndarray) -> np.ndarray:
    """Final displacement error per window, (N, T, ≥2) -> (N,)."""
    return displacement(_xy(pred, "pred", 3)[:, -1], _xy(fut, "fut", 3)[:, -1])


def quadratic_residual(fut: np.ndarray) -> np.ndarray:
    """Summed (x + y) residual sum of squares of a per-axis quadratic fit in t = 0..T−1, (N, T, ≥2) -> (N,).

    Same quantity as ``polyfit(t, p, 2, full=True)[1]`` summed over axes; computed
    for all windows at once with the orthogonal projection onto span{1, t, t²}
    (residual taken explicitly, not as ‖y‖² − ‖Qᵀy‖², to avoid cancellation).
    """
    xy = _xy(fut, "fut", 3)
    t = np.arange(xy.shape[1], dtype=np.float64)
    q, _ = np.linalg.qr(np.stack([np.ones_like(t), t, t * t], axis=1))  # (T, 3)
    resid = xy - (q @ q.T) @ xy  # (T, T) projection applied to every window and axis
    return (resid ** 2).sum(axis=(1, 2))


def nonlinear(fut: np.ndarray, threshold: float = NONLINEAR_THRESHOLD) -> np.ndarray:
    """Social-GAN non-linearity flag per window (bool (N,))."""
    return quadratic_residual(fut) >= threshold


def best_of_k(samples: np.ndarray, fut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min over K of ADE, min over K of FDE), each (N,), for samples (N, K, T, ≥2)."""
    s = _xy(samples, "samples", 4)
    f = _xy(fut, "fut", 3)[:, None]
    err = displacement(s, f)  # (N, K, T)
    return err.mean(axis=-1).min(axis=1), err[..., -1].min(axis=1)


def _best_of_k_columns(samples: np.ndarray | None, f: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Best-of-K ADE and FDE of ``samples`` (N, K, T, 2) against ``f`` (N, T, 2); NaN when None."""
    n = len(f)
    if samples is None:
        return np.full(n, np.nan), np.full(n, np.nan)
    if np.shape(samples)[0] != n or np.shape(samples)[2] != f.shape[1]:
        raise ValueError(f"per_window_errors: {name} must be (N={n}, K, {f.shape[1]}, 2), got {np.shape(samples)}")
    return best_of_k(samples, f)


def _per_window(values: np.ndarray | None, n: int, name: str) -> np.ndarray:
    """A per-window column ``(n,)`` float64, NaN when None."""
    out = np.full(n, np.nan) if values is None else np.asarray(values, dtype=np.float64)
    if out.shape != (n,):
        raise ValueError(f"per_window_errors: {name} must be ({n},), got {out.shape}")
    return out


def per_window_errors(pred_mean: np.ndarray, fut: np.ndarray, samples: np.ndarray | None = None,
                      move_accuracy: np.ndarray | None = None, window_id=None, raw_samples: np.ndarray | None = None,
                      kde_nll: np.ndarray | None = None) -> pd.DataFrame:
    """One row per window, columns :data:`COLUMNS`.

    ``samples`` (N, K, 12, 2), the forecaster's reduction of its draws, give ``ade_best20`` /
    ``fde_best20``; ``raw_samples`` (N, K, 12, 2), its first K draws as drawn, the ``_raw``
    columns; ``kde_nll`` (N,) and ``move_accuracy`` (N,) are passed through. Each is NaN when
    not given (deterministic baselines). ``window_id`` defaults to the row number.
    """
    pred, f = _xy(pred_mean, "pred_mean", 3), _xy(fut, "fut", 3)
    if pred.shape != f.shape:
        raise ValueError(f"per_window_errors: pred_mean {pred.shape} and fut {f.shape} differ")
    n = len(f)
    ade_b, fde_b = _best_of_k_columns(samples, f, "samples")
    ade_r, fde_r = _best_of_k_columns(raw_samples, f, "raw_samples")
    ids = np.arange(n).astype(str) if window_id is None else np.asarray(window_id).astype(str)
    if ids.shape != (n,):
        raise ValueError(f"per_window_errors: window_id must be ({n},), got {ids.shape}")
    return pd.DataFrame({"window_id": ids, "ade": ade(pred, f), "fde": fde(pred, f), "nonlinear": nonlinear(f),
                         "ade_best20": ade_b, "fde_best20": fde_b, "ade_best20_raw": ade_r, "fde_best20_raw": fde_r,
                         "kde_nll": _per_window(kde_nll, n, "kde_nll"),
                         "accuracy": _per_window(move_accuracy, n, "move_accuracy")}, columns=COLUMNS)


def forecast_errors(forecast: "Forecast", windows: "Windows") -> pd.DataFrame:
    """:func:`per_window_errors` of a model's forecast of ``windows`` (:func:`medirl.predict.forecast`):
    the deterministic forecast, best-of-K over its samples, and its move accuracy."""
    return per_window_errors(forecast.mean, windows.fut, samples=forecast.samples,
                             move_accuracy=forecast.move_accuracy, window_id=windows.window_id,
                             raw_samples=forecast.raw_samples, kde_nll=forecast.kde_nll)


def summarise(per_window_df: pd.DataFrame) -> dict:
    """``n_windows, ade, fde, nl_ade, nl_fraction``, then the means of :data:`SAMPLED_COLUMNS` and ``accuracy``
    (NaN when undefined)."""
    df = per_window_df
    if len(df) == 0:
        raise ValueError("summarise: no windows")
    nl = df["nonlinear"].astype(bool)

    def mean(col, rows=slice(None)):
        v = pd.to_numeric(df.loc[rows, col], errors="coerce")
        return float(v.mean()) if v.notna().any() else float("nan")

    return {"n_windows": int(len(df)), "ade": mean("ade"), "fde": mean("fde"),
            "nl_ade": mean("ade", nl) if nl.any() else float("nan"), "nl_fraction": float(nl.mean()),
            **{col: mean(col) for col in SAMPLED_COLUMNS}, "accuracy": mean("accuracy")}
