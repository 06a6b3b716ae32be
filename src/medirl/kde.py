"""KDE-NLL: the negative log-likelihood of the truth under a kernel density estimate of the forecasts.

As Trajectron++ (Salzmann et al. 2020, ``trajectron/evaluation/evaluation.py``,
``compute_kde_nll``) scores a forecaster's whole predicted distribution: per window and
forecast step ``t``, a Gaussian KDE over the M predicted positions ``x_1..x_M`` of step t,

    p_t(y) = 1/M  sum_i  N(y; x_i, H_t),    H_t = f^2 C_t,    f = M^(-1/(d+4))  (Scott's rule, d = 2),

``C_t`` the sample covariance of the M positions (divisor M - 1), exactly
``scipy.stats.gaussian_kde(x.T)``; then

    KDE-NLL = - 1/T  sum_t  max(log p_t(y_t), -20)

per window (nats, lower is better), averaged over windows by the caller (``medirl.metrics``).

One deviation, only where scipy cannot score at all: when the M positions of a step are
collinear or identical (a lattice policy whose draws all take forward or stay moves at
step 1, a standing pedestrian), ``C_t`` is singular and ``gaussian_kde`` raises
(Trajectron++ then reports NaN for the whole batch). Here the smaller eigenvalue of the
kernel covariance ``H_t`` is raised to :data:`MIN_BANDWIDTH` squared (adding the same amount
to both eigenvalues, so ``H_t`` is unchanged whenever its smaller eigenvalue is already
above it): a degenerate forecast is scored as a 1 cm wide ridge or point, which the
truth rarely sits on, instead of being dropped.

The KDE is equivariant under a similarity transform ``x -> o + s R x`` (the covariance, and so
Scott's kernel, transforms with it), so positions may be given in any per-window frame of
``scale`` metres per unit (a forecaster's lattice cells, :mod:`medirl.predict`): the
log-density gains ``-2 log s`` and :data:`MIN_BANDWIDTH` is ``MIN_BANDWIDTH / s`` units,
which gives the world-frame numbers without converting thousands of draws per window.

Vectorised over windows, draws and steps (torch, float32: a sum of Gaussians with a
closed-form 2 x 2 inverse per window and step), in chunks of :data:`KDE_CHUNK` windows; on
one core about 5 s for 24 334 windows x 2000 draws x 12 steps, where float64 numpy took 43 s.
Without the max-subtraction of a log-sum-exp: every log-kernel is <= 0, so the sum cannot
overflow, and when every term underflows (float32, below about -87) the log-density is far
below the -20 clip, which is then what it scores anyway.
"""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = ["LOG_DENSITY_FLOOR", "MIN_BANDWIDTH", "kde_nll"]

LOG_DENSITY_FLOOR = -20.0
"""Lower clip of the per-step log-density (Trajectron++'s ``log_pdf_lower_bound``)."""

MIN_BANDWIDTH = 0.01
"""Smallest kernel standard deviation (m) along any direction; only degenerate draws reach it (module docstring)."""

KDE_CHUNK = 32
"""Windows per vectorised block: 32 x 2000 draws x 12 steps keeps the temporaries at a few MB."""


def kde_nll(samples: np.ndarray | torch.Tensor, truth: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Per-window KDE-NLL (nats) of ``truth`` ``(N, T, 2)`` under draws ``samples`` ``(N, M, T, 2)``, both in
    a frame of ``scale`` ``(N,)`` metres per unit (default 1: metres; module docstring)."""
    samples = torch.as_tensor(samples)
    truth = torch.as_tensor(np.asarray(truth, dtype=np.float32), device=samples.device)
    if samples.dim() != 4 or samples.shape[-1] != 2 or tuple(truth.shape) != (samples.shape[0],) + tuple(samples.shape[2:]):
        raise ValueError(f"kde_nll: need samples (N, M, T, 2) and truth (N, T, 2), got {tuple(samples.shape)} "
                         f"and {tuple(truth.shape)}")
    n_draws = samples.shape[1]
    if n_draws < 3:
        raise ValueError(f"kde_nll: {n_draws} draws per window; a 2-D KDE needs at least 3")
    unit = np.ones(len(samples)) if scale is None else np.asarray(scale, dtype=np.float64)
    if unit.shape != (len(samples),) or not (unit > 0).all():
        raise ValueError(f"kde_nll: scale must be ({len(samples)},) positive metres per unit, got shape {unit.shape}")
    unit = torch.as_tensor(unit, device=samples.device)
    bandwidth = n_draws ** (-2.0 / 6.0) / (n_draws - 1)  # Scott's factor squared (d = 2) over the covariance divisor
    out = []
    for lo in range(0, len(samples), KDE_CHUNK):
        # float32 world coordinates: tens of metres keep micrometres, far below any kernel's width.
        x, y = samples[lo:lo + KDE_CHUNK].float(), truth[lo:lo + KDE_CHUNK, None].float()
        dx, dy = y[..., 0] - x[..., 0], y[..., 1] - x[..., 1]  # offsets from the truth, contiguous (n, M, T)
        cx, cy = dx - dx.mean(dim=1, keepdim=True), dy - dy.mean(dim=1, keepdim=True)  # covariance of dx = of x
        a, c, b = ((u * v).sum(dim=1).double() * bandwidth for u, v in ((cx, cx), (cy, cy), (cx, cy)))  # (n, T)
        smallest = 0.5 * (a + c) - torch.sqrt((0.5 * (a - c)) ** 2 + b ** 2)
        s = unit[lo:lo + KDE_CHUNK, None]
        lift = ((MIN_BANDWIDTH / s) ** 2 - smallest).clamp_min(0.0)
        a, c = a + lift, c + lift
        det = a * c - b * b
        log_kernel = (-0.5 * c / det).float()[:, None] * dx * dx  # -(1/2) r^T H^-1 r, (n, M, T)
        log_kernel.addcmul_((b / det).float()[:, None] * dx, dy).addcmul_((-0.5 * a / det).float()[:, None] * dy, dy)
        log_sum = log_kernel.exp_().sum(dim=1).double().log()
        log_density = log_sum - math.log(n_draws) - math.log(2 * math.pi) - 0.5 * det.log() - 2 * s.log()
        out.append(-log_density.clamp_min(LOG_DENSITY_FLOOR).mean(dim=1))
    return torch.cat(out).cpu().numpy() if out else np.zeros(0)
