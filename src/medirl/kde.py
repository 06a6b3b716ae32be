"""KDE-NLL: the negative log-likelihood of the truth under a kernel density estimate of the forecasts.

As Trajectron++ (Salzmann et al. 2020, ``trajectron/evaluation/evaluation.py``,
``compute_kde_nll``) scores a forecaster's whole predicted distribution: per window and
forecast step ``t``, a Gaussian KDE over the M predicted positions ``x_1..x_M`` of step t,

    p_t(y) = 1/M  sum_i  N(y; x_i, H_t),    H_t = f^2 C_t,    f = M^(-1/(d+4))  (Scott's rule, d = 2),

``C_t`` the sample covariance of the M positions (divisor M - 1), exactly
``scipy.stats.gaussian_kde(x.T)``; then

    KDE-NLL = - 1/T  sum_t  max(log p_t(y_t), -20)

per window (nats, lower is better), averaged over windows by the caller (``medirl.metrics``).
Wherever ``H_t`` is not singular this is scipy's number to rounding (below 1e-6 nats; tests/test_kde.py).

The one deviation is where ``H_t`` is singular, or numerically so: its smaller eigenvalue at most
:data:`SINGULAR_RATIO` times the larger (the draws' spread across their main axis at most a millionth
of the spread along it). Exactly singular are the M positions of a step that are collinear or
identical (a lattice policy whose draws all take forward or stay moves at step 1, a standing
pedestrian); there ``gaussian_kde`` raises (and Trajectron++ reports NaN for the whole batch).
In the numerically singular band scipy raises or scores, depending on the rounding of the
covariance, a number that float64 rounding decides (two roundings of the same draws differ
there by tenths of a nat). Identical draws fall in it too: the rounding of their mean leaves
a covariance of about 1e-26 m^2, which scipy may factor, and then scores a standing pedestrian's
truth at a log-density of about 75 (ETH's test windows), where the 1 cm kernel here gives 7.4.
In both cases the kernel covariance here is ``H_t + (MIN_BANDWIDTH^2 - l) I``, ``l`` the smaller
eigenvalue of ``H_t``: the smaller eigenvalue raised to :data:`MIN_BANDWIDTH` squared, the larger
by the same amount, so a degenerate forecast is scored as a 1 cm wide ridge or point, which the
truth rarely sits on, instead of being dropped.
Every other ``H_t`` is used as it is, however narrow.

The KDE is equivariant under a similarity transform ``x -> o + s R x`` (the covariance, and so
Scott's kernel, transforms with it), so positions may be given in any per-window frame of
``scale`` metres per unit (a forecaster's lattice cells, :mod:`medirl.predict`): the
log-density gains ``-2 log s`` and :data:`MIN_BANDWIDTH` is ``MIN_BANDWIDTH / s`` units,
which gives the world-frame numbers without converting thousands of draws per window.

Vectorised over windows, draws and steps (torch), in chunks of :data:`KDE_CHUNK` windows
(:data:`KDE_DRAWS_CHUNK` over every draw). The
offsets from the truth, the covariance and the whitened offsets are float64: with the closed-form
factor ``r^T H^-1 r = r_y^2 / c + (r_x - (b/c) r_y)^2 c / det H`` (``H = [[a, b], [b, c]]``) a kernel
a million times longer than wide keeps its quadratic form to about 1e-6. Only the kernels
``exp(-r^T H^-1 r / 2)`` and their sum over the draws are float32 (relative error about 1e-6).
Without the max-subtraction of a log-sum-exp: every log-kernel is <= 0, so the sum cannot
overflow, and when every term underflows (float32, below about -87) the log-density is far
below the -20 clip, which is then what it scores anyway. A kernel below float32's smallest
normal number (log-kernel below :data:`NORMAL_LOG_KERNEL`) is taken as 0 without its ``exp``,
which on x86 takes a slow path for a subnormal or zero result (ten times slower than the
normal range), and most of a lattice's states are that far from the truth. Such a kernel is
below 1.2e-38 per draw, whereas a step clears the -20 clip only where its kernel sum per draw
exceeds ``2 pi e^-20 sqrt(det H)`` (metres), above 1e-27 unless the draws lie within a
micrometre (``det H`` is at least 1e-12 of its larger eigenvalue squared): dropping it
changes no step's score.
"""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = ["LOG_DENSITY_FLOOR", "MIN_BANDWIDTH", "SINGULAR_RATIO", "kde_nll", "kde_nll_of_counts", "kde_nll_of_lines"]

LOG_DENSITY_FLOOR = -20.0
"""Lower clip of the per-step log-density (Trajectron++'s ``log_pdf_lower_bound``)."""

MIN_BANDWIDTH = 0.01
"""Kernel standard deviation (m) across a singular step's draws (module docstring)."""

SINGULAR_RATIO = 1e-12
"""A kernel covariance whose smaller eigenvalue is at most this fraction of its larger is singular (module docstring)."""

NORMAL_LOG_KERNEL = math.log(float(np.finfo(np.float32).tiny))
"""Log-kernel (about -87.34) below which the float32 kernel is subnormal or 0, and is taken as 0 (module docstring)."""

KDE_CHUNK = 32
"""Windows per vectorised block: 32 x 2000 draws x 12 steps keeps the temporaries at a few tens of MB."""

KDE_DRAWS_CHUNK = 8
"""Windows per vectorised block of :func:`kde_nll` (every draw a term): 8 x 2000 draws x 12 steps are 1.5 MB
per temporary, which stay in the core's cache and in the allocator's heap, where :data:`KDE_CHUNK`'s 6 MB
are fresh pages from the OS each block (a quarter of the time on 500 windows of 2000 draws)."""


def _check_scale(scale: np.ndarray | None, n: int, device: torch.device) -> torch.Tensor:
    unit = np.ones(n) if scale is None else np.asarray(scale, dtype=np.float64)
    if unit.shape != (n,) or not (unit > 0).all():
        raise ValueError(f"kde_nll: scale must be ({n},) positive metres per unit, got shape {unit.shape}")
    return torch.as_tensor(unit, device=device)


def _nll(dx: torch.Tensor, dy: torch.Tensor, count: torch.Tensor | None, n_draws: int, s: torch.Tensor) -> torch.Tensor:
    """Per-window KDE-NLL from the offsets ``dx, dy`` ``(n, P, T)`` (float64, consumed) of the truth from
    P points, each standing for ``count`` ``(n, P, T)`` of the ``n_draws`` draws (None: one each), in a
    frame of ``s`` ``(n, 1)`` metres per unit (module docstring)."""
    bandwidth = n_draws ** (-2.0 / 6.0) / (n_draws - 1)  # Scott's factor squared (d = 2) over the covariance divisor
    if count is None:
        cx, cy = dx - dx.mean(dim=1, keepdim=True), dy - dy.mean(dim=1, keepdim=True)  # covariance of dx = of x
        wx, wy = cx, cy
    else:
        cx = dx - (count * dx).sum(dim=1, keepdim=True) / n_draws
        cy = dy - (count * dy).sum(dim=1, keepdim=True) / n_draws
        wx, wy = count * cx, count * cy
    a, c, b = ((u * v).sum(dim=1) * bandwidth for u, v in ((wx, cx), (wy, cy), (wx, cy)))  # H_t, (n, T)
    half_gap = torch.sqrt((0.5 * (a - c)) ** 2 + b ** 2)
    smallest, largest = 0.5 * (a + c) - half_gap, 0.5 * (a + c) + half_gap  # eigenvalues of H_t
    lift = torch.where(smallest <= SINGULAR_RATIO * largest, (MIN_BANDWIDTH / s) ** 2 - smallest, 0.0)
    a, c = a + lift, c + lift
    det = a * c - b * b
    along = torch.addcmul(dx, dy, (-b / c)[:, None]).mul_((c / det).sqrt()[:, None])  # (r_x - (b/c) r_y) sqrt(c / det H)
    across = dy.mul_(c.rsqrt()[:, None])
    quadratic = along.mul_(along).addcmul_(across, across)  # r^T H^-1 r, (n, P, T)
    log_kernel = quadratic.float().mul_(-0.5)
    normal = log_kernel >= NORMAL_LOG_KERNEL
    kernel = log_kernel.masked_fill_(~normal, 0.0).exp_().mul_(normal)  # exp(0) = 1, then 0
    log_sum = (kernel if count is None else kernel.mul_(count)).sum(dim=1).double().log()
    log_density = log_sum - math.log(n_draws) - math.log(2 * math.pi) - 0.5 * det.log() - 2 * s.log()
    return -log_density.clamp_min(LOG_DENSITY_FLOOR).mean(dim=1)


def kde_nll(samples: np.ndarray | torch.Tensor, truth: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Per-window KDE-NLL (nats) of ``truth`` ``(N, T, 2)`` under draws ``samples`` ``(N, M, T, 2)``, both in
    a frame of ``scale`` ``(N,)`` metres per unit (default 1: metres; module docstring)."""
    samples = torch.as_tensor(samples)
    truth = torch.as_tensor(np.asarray(truth, dtype=np.float64), device=samples.device)
    if samples.dim() != 4 or samples.shape[-1] != 2 or tuple(truth.shape) != (samples.shape[0],) + tuple(samples.shape[2:]):
        raise ValueError(f"kde_nll: need samples (N, M, T, 2) and truth (N, T, 2), got {tuple(samples.shape)} "
                         f"and {tuple(truth.shape)}")
    n_draws = samples.shape[1]
    if n_draws < 3:
        raise ValueError(f"kde_nll: {n_draws} draws per window; a 2-D KDE needs at least 3")
    unit = _check_scale(scale, len(samples), samples.device)
    out = []
    for lo in range(0, len(samples), KDE_DRAWS_CHUNK):
        x, y = samples[lo:lo + KDE_DRAWS_CHUNK], truth[lo:lo + KDE_DRAWS_CHUNK, None]
        dx, dy = y[..., 0] - x[..., 0], y[..., 1] - x[..., 1]  # float64 offsets from the truth (n, M, T)
        out.append(_nll(dx, dy, None, n_draws, unit[lo:lo + KDE_DRAWS_CHUNK, None]))
    return torch.cat(out).cpu().numpy() if out else np.zeros(0)


def kde_nll_of_lines(origin: np.ndarray, steps: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """:func:`kde_nll` of draws on straight lines, ``x_{i,t} = origin + t steps_i`` (t = 1..T, constant-velocity
    draws: :func:`medirl.baselines.straight_lines`), of ``origin`` ``(N, 2)``, ``steps`` ``(N, M, 2)`` and
    ``truth`` ``(N, T, 2)`` in metres.

    The same numbers as :func:`kde_nll` of ``straight_lines(origin, steps, T)`` (the positions of each block
    of windows are computed by the same operations, where the offsets need them), without holding every
    window's ``(M, T, 2)`` positions (196 MB for 512 windows of 2000 draws)."""
    steps = torch.as_tensor(np.asarray(steps, dtype=np.float64))
    origin = torch.as_tensor(np.asarray(origin, dtype=np.float64))
    truth = torch.as_tensor(np.asarray(truth, dtype=np.float64))
    n, n_draws = steps.shape[:2]
    if steps.dim() != 3 or steps.shape[-1] != 2 or tuple(origin.shape) != (n, 2) or truth.dim() != 3 \
            or tuple(truth.shape[0::2]) != (n, 2):
        raise ValueError(f"kde_nll_of_lines: need origin (N, 2), steps (N, M, 2) and truth (N, T, 2), got "
                         f"{tuple(origin.shape)}, {tuple(steps.shape)} and {tuple(truth.shape)}")
    if n_draws < 3:
        raise ValueError(f"kde_nll_of_lines: {n_draws} draws per window; a 2-D KDE needs at least 3")
    t = torch.arange(1, truth.shape[1] + 1, dtype=torch.float64)
    out = []
    for lo in range(0, n, KDE_DRAWS_CHUNK):
        block = slice(lo, lo + KDE_DRAWS_CHUNK)
        dx, dy = (truth[block, None, :, axis] - (steps[block, :, axis, None] * t).add_(origin[block, None, None, axis])
                  for axis in range(2))  # offsets from the truth (n, M, T), as kde_nll's
        out.append(_nll(dx, dy, None, n_draws, torch.ones(len(dx), 1, dtype=torch.float64)))
    return torch.cat(out).numpy() if out else np.zeros(0)


def kde_nll_of_counts(counts: torch.Tensor, points: torch.Tensor, truth: np.ndarray,
                      scale: np.ndarray | None = None) -> np.ndarray:
    """:func:`kde_nll` of draws that take a few distinct positions: ``counts`` ``(N, T, P)`` draws of each
    window and step at ``points`` ``(P, 2)`` (a lattice forecaster's states), ``truth`` ``(N, T, 2)``.

    The KDE of M draws of which ``counts[n, t, p]`` sit at ``points[p]`` (M = each step's sum):
    the same sums in P terms, each weighted by its count, instead of M."""
    if counts.dim() != 3 or points.dim() != 2 or counts.shape[-1] != points.shape[0] or points.shape[-1] != 2:
        raise ValueError(f"kde_nll_of_counts: need counts (N, T, P) and points (P, 2), got {tuple(counts.shape)} "
                         f"and {tuple(points.shape)}")
    truth = torch.as_tensor(np.asarray(truth, dtype=np.float64), device=counts.device)
    if tuple(truth.shape) != tuple(counts.shape[:2]) + (2,):
        raise ValueError(f"kde_nll_of_counts: truth {tuple(truth.shape)} for counts {tuple(counts.shape)}")
    totals = counts.sum(dim=-1)
    n_draws = int(totals[0, 0]) if counts.numel() else 0
    if counts.numel() and not (totals == n_draws).all():
        raise ValueError("kde_nll_of_counts: every window and step must count the same number of draws")
    if counts.numel() and n_draws < 3:
        raise ValueError(f"kde_nll_of_counts: {n_draws} draws per window; a 2-D KDE needs at least 3")
    unit = _check_scale(scale, len(counts), counts.device)
    points = points.double()
    out = []
    for lo in range(0, len(counts), KDE_CHUNK):
        count = counts[lo:lo + KDE_CHUNK].transpose(1, 2).double().contiguous()  # (n, P, T), like the offsets
        y = truth[lo:lo + KDE_CHUNK, None]
        dx, dy = y[..., 0] - points[None, :, 0, None], y[..., 1] - points[None, :, 1, None]
        out.append(_nll(dx, dy, count, n_draws, unit[lo:lo + KDE_CHUNK, None]))
    return torch.cat(out).cpu().numpy() if out else np.zeros(0)
