"""Best-of-K sample sets: oversample, then reduce to K representatives.

Raw policy rollouts (or noisy constant-velocity draws) put most of their K = 20
samples near the mode, so a best-of-20 metric rewards a sampler for *spread*,
not only for a good distribution.  Following P2T (Deo & Trivedi 2020: 1000
rollouts, K-means to K) and Y-Net's test-time sampling, every forecaster of
the study (each MEDIRL variant and the ``cv_sampled`` baseline) draws
``oversample`` trajectories and hands them to the same :func:`reduce_samples`,
so that a best-of-K comparison is a comparison of models, not of samplers.

Reduction (``PredictConfig.reduction``; ``PredictConfig.oversample`` draws per window):

``none``
    the first K draws as drawn (the draws are i.i.d.): raw rollouts, the paper's sampler.
``kmeans``
    K - 1 clusters of the trajectory endpoints by Lloyd's algorithm, started from a
    farthest-point seeding (first seed: the endpoint nearest the endpoints' mean, so the
    seeding is deterministic); each representative is the member-mean trajectory of its
    cluster; plus the deterministic forecast.

With ``kmeans`` the deterministic forecast is one of the K, so best-of-K is never worse
than the deterministic error.

The clusters are those of the endpoints in the deterministic forecast's frame (metres); the
representatives may be averaged in another frame that a similarity map takes there (a lattice
forecaster's cells): the mean commutes with the map, so only the K - 1 representatives are
mapped, not every draw.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from medirl.settings import REDUCTIONS

__all__ = ["reduce_samples"]

REDUCE_CHUNK = 256
"""Windows reduced together (bounds the (windows, draws, clusters) temporaries)."""

KMEANS_ITERATIONS = 15
"""Lloyd iterations; assignments of 500 endpoints to 19 clusters settle within about 10."""


def _seed_indices(end: torch.Tensor, k: int) -> torch.Tensor:
    """Farthest-point seeding ``(N, k)`` of endpoints ``(N, M, 2)``; first = nearest the mean."""
    n, m, _ = end.shape
    rows = torch.arange(n)
    first = (end - end.mean(dim=1, keepdim=True)).norm(dim=-1).argmin(dim=1)
    chosen = [first]
    nearest = (end - end[rows, first][:, None]).norm(dim=-1)  # (N, M) distance to the chosen set
    for _ in range(1, k):
        nxt = nearest.argmax(dim=1)
        chosen.append(nxt)
        nearest = torch.minimum(nearest, (end - end[rows, nxt][:, None]).norm(dim=-1))
    return torch.stack(chosen, dim=1)


def _cluster_means(values: torch.Tensor, assign: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-cluster sums ``(N, k, F)`` of ``values`` ``(N, M, F)`` under ``assign`` ``(N, M)``, and the counts ``(N, k)``."""
    n, _, f = values.shape
    sums = values.new_zeros(n, k, f).scatter_add_(1, assign.unsqueeze(-1).expand(-1, -1, f), values)
    counts = values.new_zeros(n, k).scatter_add_(1, assign, torch.ones_like(assign, dtype=values.dtype))
    return sums, counts


def _kmeans(trajectories: torch.Tensor, end: torch.Tensor, k: int) -> torch.Tensor:
    """Member-mean trajectories ``(N, k, H, 2)`` of K-means clusters of the endpoints ``end`` ``(N, M, 2)``."""
    n, m, h, _ = trajectories.shape
    rows = torch.arange(n)[:, None]
    centres = end[rows, _seed_indices(end, k)]  # (N, k, 2)
    for _ in range(KMEANS_ITERATIONS):
        sums, counts = _cluster_means(end, torch.cdist(end, centres).argmin(dim=-1), k)
        # A cluster that lost all members keeps its centre (it is re-tried next round).
        centres = torch.where(counts[..., None] > 0, sums / counts.clamp_min(1)[..., None], centres)
    sums, counts = _cluster_means(trajectories.reshape(n, m, h * 2), torch.cdist(end, centres).argmin(dim=-1), k)
    means = sums / counts.clamp_min(1)[..., None]
    # An empty final cluster (duplicate endpoints) takes the trajectory nearest its centre.
    fallback = trajectories[rows, torch.cdist(centres, end).argmin(dim=-1)].reshape(n, k, h * 2)
    return torch.where(counts[..., None] > 0, means, fallback).reshape(n, k, h, 2)


def reduce_samples(trajectories: np.ndarray | torch.Tensor, deterministic: np.ndarray, n_samples: int, reduction: str,
                   endpoints: np.ndarray | None = None,
                   to_frame: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Reduce ``(N, M, H, 2)`` drawn trajectories to ``(N, K, H, 2)`` forecasts, K = ``n_samples``.

    ``deterministic`` ``(N, H, 2)`` is the forecaster's deterministic forecast, kept as the
    first of the K by ``kmeans`` (module docstring). The reduction draws
    nothing: the randomness is all in the (seeded) draws, so the same draws give the same K.
    The clusters are those of ``endpoints`` ``(N, M, 2)`` (default: the trajectories' last
    points); the representatives are made from ``trajectories`` and mapped by ``to_frame``
    (default: as they are) into the frame of ``deterministic`` and ``endpoints``.
    """
    trajectories = torch.as_tensor(trajectories, dtype=torch.float64)
    n, m, h, d = trajectories.shape
    if reduction not in REDUCTIONS:
        raise ValueError(f"reduce_samples: reduction must be one of {list(REDUCTIONS)}, got {reduction!r}")
    if m < n_samples:
        raise ValueError(f"reduce_samples: {m} draws per window, need at least n_samples = {n_samples}")
    to_frame = to_frame or (lambda xy: xy)
    if reduction == "none":
        return to_frame(trajectories[:, :n_samples].numpy().copy())
    if deterministic.shape != (n, h, d):
        raise ValueError(f"reduce_samples: deterministic has shape {deterministic.shape}, expected {(n, h, d)}")
    k = n_samples - 1
    if k == 0:
        return deterministic[:, None].copy()
    end = trajectories[:, :, -1] if endpoints is None else torch.from_numpy(np.ascontiguousarray(endpoints, dtype=np.float64))
    picked = torch.empty(n, k, h, d, dtype=torch.float64)
    # Chunks of windows keep the (windows, draws, clusters) temporaries in cache: one pass over
    # 24 334 windows x 500 draws at once took 110 s, in chunks of 256 about 10 s.
    for lo in range(0, n, REDUCE_CHUNK):
        picked[lo:lo + REDUCE_CHUNK] = _kmeans(trajectories[lo:lo + REDUCE_CHUNK], end[lo:lo + REDUCE_CHUNK], k)
    return np.concatenate([deterministic[:, None], to_frame(picked.numpy())], axis=1)
