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

The draws may come in another frame than the deterministic forecast's metres, one that a
similarity map takes there (a lattice forecaster's cells): distances in it are the metres'
over one scale, so its clusters are those in metres, and the mean commutes with the map, so
only the K - 1 representatives are mapped, not every draw. A lattice forecaster's draws end
on integer cells, where the distances of the seeding and of the first assignment are exact
and a tie (frequent on a lattice) goes to the lowest index wherever in the world the
window lies; in rotated metres, rounding would decide it.

Lattice rollouts end in few distinct states (170 of 1000 on univ): they come with their
:func:`distinct_endpoints`, and the distances to the centres are computed once per distinct
endpoint; the centres are still the means over the draws, summed draw by draw.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
import torch

from medirl.settings import REDUCTIONS

__all__ = ["DistinctEndpoints", "distinct_endpoints", "reduce_samples"]

REDUCE_CHUNK = 32
"""Windows reduced together: their (windows, points, clusters) distances (5 MB at 1000 points) stay in cache."""

KMEANS_ITERATIONS = 15
"""Most Lloyd iterations; a window stops earlier once none of its assignments changes (a fixed
point: every further iteration would give it the same centres)."""


class DistinctEndpoints(NamedTuple):
    """The distinct endpoints of discrete draws (:func:`distinct_endpoints`), U of them per window
    at most, in the order of their first draw (padded with count 0)."""

    counts: torch.Tensor
    """float64 (N, U) draws ending at each distinct endpoint (0 = padding)."""
    member: torch.Tensor
    """long (N, M) the distinct endpoint of each draw."""
    first: torch.Tensor
    """long (N, U) the first draw ending at each distinct endpoint (M for padding)."""


def distinct_endpoints(end_labels: torch.Tensor, n_labels: int) -> DistinctEndpoints:
    """The distinct endpoints of discrete draws whose ends are ``end_labels`` ``(N, M)`` in
    ``[0, n_labels)`` (a lattice forecaster's end states).

    Identical endpoints share every K-means assignment, so :func:`reduce_samples` computes the
    distances to the centres once per distinct endpoint, in U instead of M terms.
    """
    n, m = end_labels.shape
    device = end_labels.device
    draw = torch.arange(m, device=device).expand(n, m)
    first = torch.full((n, n_labels), m, dtype=torch.long, device=device).scatter_reduce_(1, end_labels, draw, reduce="amin")
    counts = torch.zeros(n, n_labels, dtype=torch.float64, device=device).scatter_add_(
        1, end_labels, torch.ones(n, m, dtype=torch.float64, device=device))
    order = first.argsort(dim=1, stable=True)  # labels by first draw; labels never drawn last
    rank = torch.empty_like(order).scatter_(1, order, torch.arange(n_labels, device=device).expand(n, n_labels))
    labels = order[:, :int((counts > 0).sum(dim=1).max()) if n else 0]
    return DistinctEndpoints(counts.gather(1, labels), rank.gather(1, end_labels), first.gather(1, labels))


def _seed_indices(points: torch.Tensor, present: torch.Tensor, mean: torch.Tensor, k: int) -> torch.Tensor:
    """Farthest-point seeding ``(N, k)`` of points ``(N, U, 2)``: the first is the one nearest ``mean``
    ``(N, 2)``; points not ``present`` (padding) are never chosen; ties go to the lowest index."""
    rows = torch.arange(len(points))
    first = (points - mean[:, None]).norm(dim=-1).masked_fill_(~present, math.inf).argmin(dim=1)
    chosen = [first]
    nearest = (points - points[rows, first][:, None]).norm(dim=-1).masked_fill_(~present, -1.0)  # distance to the chosen set
    for _ in range(1, k):
        nxt = nearest.argmax(dim=1)
        chosen.append(nxt)
        nearest = torch.minimum(nearest, (points - points[rows, nxt][:, None]).norm(dim=-1))
    return torch.stack(chosen, dim=1)


def _cluster_means(values: torch.Tensor, assign: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-cluster sums ``(N, k, F)`` of ``values`` ``(N, M, F)`` under ``assign`` ``(N, M)``, and the counts ``(N, k)``."""
    n, _, f = values.shape
    sums = values.new_zeros(n, k, f).scatter_add_(1, assign.unsqueeze(-1).expand(-1, -1, f), values)
    counts = values.new_zeros(n, k).scatter_add_(1, assign, torch.ones_like(assign, dtype=values.dtype))
    return sums, counts


def _distances(points: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """Squared Euclidean distances ``(N, U, k)`` from points ``(N, U, 2)`` to centres ``(N, k, 2)``, from the
    differences (``torch.cdist`` expands the square, which loses digits where the points are far from
    the origin and close to each other, and takes a root that no comparison needs)."""
    dx = points[:, :, None, 0] - centres[:, None, :, 0]
    dy = points[:, :, None, 1] - centres[:, None, :, 1]
    return dx.mul_(dx).addcmul_(dy, dy)


def _lloyd(points: torch.Tensor, present: torch.Tensor, member: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """K-means of the draws whose endpoints are ``points[member]`` (``points`` ``(N, U, 2)`` the distinct
    ones, ``member`` ``(N, M)``): the centres ``(N, k, 2)`` and each distinct point's cluster ``(N, U)``.

    Distances and assignments are computed once per distinct point; the centres are the means
    over the draws, summed draw by draw."""
    rows = torch.arange(len(points))[:, None]
    ends = points.gather(1, member[..., None].expand(-1, -1, 2))  # (N, M, 2) every draw's endpoint
    centres = points[rows, _seed_indices(points, present, ends.mean(dim=1), k)]  # (N, k, 2)
    assign = _distances(points, centres).argmin(dim=-1).masked_fill_(~present, 0)
    active = torch.arange(len(points))  # the windows whose assignments still change
    for _ in range(KMEANS_ITERATIONS):
        sums, counts = _cluster_means(ends[active], assign[active].gather(1, member[active]), k)
        # A cluster that lost all members keeps its centre (it is re-tried next round).
        moved_centres = torch.where(counts[..., None] > 0, sums / counts.clamp_min(1)[..., None], centres[active])
        centres[active] = moved_centres
        now = _distances(points[active], moved_centres).argmin(dim=-1).masked_fill_(~present[active], 0)
        changed = (now != assign[active]).any(dim=1)
        assign[active] = now
        active = active[changed]
        if not len(active):
            break
    return centres, assign


def _kmeans(trajectories: torch.Tensor, points: torch.Tensor, present: torch.Tensor, member: torch.Tensor,
            first: torch.Tensor, k: int) -> torch.Tensor:
    """Member-mean trajectories ``(N, k, H, 2)`` of K-means clusters of the draws ``(N, M, H, 2)``, whose
    endpoints are ``points[member]`` (:func:`_lloyd`), point u first drawn as draw ``first[u]``."""
    n, m, h, _ = trajectories.shape
    rows = torch.arange(n)[:, None]
    centres, assign = _lloyd(points, present, member, k)
    sums, counts = _cluster_means(trajectories.reshape(n, m, h * 2), assign.gather(1, member), k)
    means = sums / counts.clamp_min(1)[..., None]
    # An empty final cluster (duplicate endpoints) takes the first draw of the point nearest its centre.
    nearest = _distances(centres, points).masked_fill_(~present[:, None, :], math.inf).argmin(dim=-1)
    fallback = trajectories[rows, first.gather(1, nearest)].reshape(n, k, h * 2)
    return torch.where(counts[..., None] > 0, means, fallback).reshape(n, k, h, 2)


def reduce_samples(trajectories: np.ndarray | torch.Tensor, deterministic: np.ndarray, n_samples: int, reduction: str,
                   to_frame: Callable[[np.ndarray], np.ndarray] | None = None,
                   distinct: DistinctEndpoints | None = None) -> np.ndarray:
    """Reduce ``(N, M, H, 2)`` drawn trajectories to ``(N, K, H, 2)`` forecasts, K = ``n_samples``.

    ``deterministic`` ``(N, H, 2)`` is the forecaster's deterministic forecast, kept as the
    first of the K by ``kmeans`` (module docstring). The reduction draws
    nothing: the randomness is all in the (seeded) draws, so the same draws give the same K.
    The clusters are those of the trajectories' endpoints in their own frame; the
    representatives are mapped by ``to_frame`` (default: as they are) into the frame of
    ``deterministic``. Discrete draws (a lattice forecaster's) may come with their
    ``distinct`` endpoints (:func:`distinct_endpoints`): the same clusters, in fewer terms.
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
    if distinct is None:
        present = torch.ones(n, m, dtype=torch.bool)
        member = first = torch.arange(m).expand(n, m)
    else:
        if tuple(distinct.member.shape) != (n, m):
            raise ValueError(f"reduce_samples: distinct endpoints of {tuple(distinct.member.shape)} draws "
                             f"for {(n, m)} draws")
        present, member, first = distinct.counts.cpu() > 0, distinct.member.cpu(), distinct.first.cpu()
    points = trajectories[torch.arange(n)[:, None], first.clamp_max(m - 1), -1]  # (N, U, 2) distinct endpoints
    picked = torch.empty(n, k, h, d, dtype=torch.float64)
    for lo in range(0, n, REDUCE_CHUNK):
        c = slice(lo, lo + REDUCE_CHUNK)
        picked[c] = _kmeans(trajectories[c], points[c], present[c], member[c], first[c], k)
    return np.concatenate([deterministic[:, None], to_frame(picked.numpy())], axis=1)
