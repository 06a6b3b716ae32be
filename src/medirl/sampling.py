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
endpoint; the centres are still the means over the draws: of integer cells, the count-weighted
sums over the distinct endpoints are the sums draw by draw exactly.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
import torch

from medirl.baselines import straight_lines
from medirl.settings import REDUCTIONS

__all__ = ["DistinctEndpoints", "distinct_endpoints", "reduce_samples", "reduce_straight_lines"]

REDUCE_CHUNK = 32
"""Windows reduced together: the two (windows, clusters, points) buffers of their distances (5 MB each at
1000 points, :class:`_Workspace`) stay in cache."""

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


def _seed_indices(coords: torch.Tensor, present: torch.Tensor, mean: torch.Tensor, k: int) -> torch.Tensor:
    """Farthest-point seeding ``(N, k)`` of the points ``coords`` ``(N, 2, U)`` (each coordinate a contiguous
    row per window): the first is the one nearest ``mean`` ``(N, 2)``; points not ``present`` (padding) are
    never chosen; ties go to the lowest index.

    By squared distances (a root orders as its square), each step's written into the same two buffers
    (fresh ones would be fresh pages each step, :class:`_Workspace`)."""
    rows = torch.arange(len(coords))
    dx, dy = coords.new_empty(coords.shape[0], coords.shape[2]), coords.new_empty(coords.shape[0], coords.shape[2])

    def squared_distances_to(centre: torch.Tensor) -> torch.Tensor:
        torch.sub(coords[:, 0], centre[:, 0, None], out=dx)
        torch.sub(coords[:, 1], centre[:, 1, None], out=dy)
        return dx.mul_(dx).addcmul_(dy, dy)

    first = squared_distances_to(mean).masked_fill_(~present, math.inf).argmin(dim=1)
    chosen = [first]
    nearest = squared_distances_to(coords[rows, :, first]).masked_fill(~present, -1.0)  # to the chosen set
    for _ in range(1, k):
        nxt = nearest.argmax(dim=1)
        chosen.append(nxt)
        torch.minimum(nearest, squared_distances_to(coords[rows, :, nxt]), out=nearest)
    return torch.stack(chosen, dim=1)


def _cluster_means(values: torch.Tensor, assign: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-cluster sums ``(N, k, ...)`` of ``values`` ``(N, M, ...)`` under ``assign`` ``(N, M)``, and the counts
    ``(N, k)``. The values are read in their own layout (a lattice forecaster's draws come step-major),
    not copied into a contiguous one."""
    n, m = assign.shape
    index = assign.reshape(n, m, *(1,) * (values.dim() - 2)).expand_as(values)
    sums = values.new_zeros(n, k, *values.shape[2:]).scatter_add_(1, index, values)
    counts = values.new_zeros(n, k).scatter_add_(1, assign, torch.ones_like(assign, dtype=values.dtype))
    return sums, counts


def _squared_distances(px: torch.Tensor, py: torch.Tensor, cx: torch.Tensor, cy: torch.Tensor,
                       out: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
    """Squared Euclidean distances ``(N, k, U)`` from centres ``(cx, cy)`` ``(N, k)`` to points ``(px, py)``
    ``(N, U)``, from the differences (``torch.cdist`` expands the square, which loses digits where the
    points are far from the origin and close to each other, and takes a root that no comparison needs),
    into the first of ``out`` (two ``(N, k, U)`` buffers) if given.

    Points last: each coordinate is one contiguous row per window, so the broadcasts stream."""
    dx, dy = (px[:, None, :] - cx[:, :, None], py[:, None, :] - cy[:, :, None]) if out is None else (
        torch.sub(px[:, None, :], cx[:, :, None], out=out[0]), torch.sub(py[:, None, :], cy[:, :, None], out=out[1]))
    return dx.mul_(dx).addcmul_(dy, dy)


class _Workspace(NamedTuple):
    """The buffers of :func:`_nearest_centres` for up to N windows, U points and k centres, allocated once
    per :func:`_lloyd`: the temporaries of one assignment are megabytes, which the allocator takes
    from the OS afresh each time, and faulting their pages in costs more than the arithmetic."""

    dx: torch.Tensor
    """float64 (N, k, U) x offsets, then the squared distances, then the priorities of the nearest."""
    dy: torch.Tensor
    """float64 (N, k, U) y offsets."""

    @classmethod
    def for_shape(cls, n: int, k: int, u: int) -> "_Workspace":
        return cls(torch.empty(n, k, u, dtype=torch.float64), torch.empty(n, k, u, dtype=torch.float64))


def _nearest_centres(coords: torch.Tensor, centres: torch.Tensor, work: _Workspace) -> torch.Tensor:
    """The nearest of the centres ``(N, 2, k)`` to each of the points ``(N, 2, U)`` (:func:`_squared_distances`),
    ``(N, U)``, the lowest index on ties (``argmin``'s rule), in the first N windows' part of ``work``.

    The lowest tied index j is the one of the highest priority k - j among the centres at the minimum
    (``<=`` the minimum: equal to it), in place in the distances' buffer: a minimum and a maximum over
    the centres' dimension vectorise across the points, an ``argmin`` over it does not."""
    n, _, k = centres.shape
    squared = _squared_distances(coords[:, 0], coords[:, 1], centres[:, 0], centres[:, 1],
                                 out=(work.dx[:n], work.dy[:n]))
    priorities = torch.arange(k, 0, -1, dtype=squared.dtype)[:, None]
    return k - squared.le_(squared.amin(dim=1, keepdim=True)).mul_(priorities).amax(dim=1).long()


def _lloyd(points: torch.Tensor, present: torch.Tensor, weight: torch.Tensor | None,
           k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """K-means of the draws' endpoints, ``points`` ``(N, U, 2)`` each standing for ``weight`` ``(N, U)`` draws
    (None: one each, every draw a point): the centres ``(N, 2, k)`` and each point's cluster ``(N, U)``.

    Distances and assignments are computed once per point. The means (the draws' mean, which starts
    the seeding, and the centres) are over the draws: with ``weight`` (integer cells, :func:`reduce_samples`)
    from the count-weighted sums of the points, which are the sums draw by draw exactly (integers);
    without, from the sums point by point in draw order, as the draws come."""
    n, u = present.shape
    rows = torch.arange(n)[:, None]
    coords = points.transpose(1, 2).contiguous()  # (N, 2, U): each coordinate a contiguous row per window
    # (N, 3, U) the terms of the sums: x, y, draws
    if weight is None:
        mean = points.mean(dim=1)
        terms = torch.cat([coords, torch.ones(n, 1, u, dtype=points.dtype)], dim=1)
    else:
        mean = (weight[..., None] * points).sum(dim=1) / weight.sum(dim=1, keepdim=True)
        terms = torch.cat([coords * weight[:, None], weight[:, None]], dim=1)
    centres = points[rows, _seed_indices(coords, present, mean, k)].transpose(1, 2).contiguous()  # (N, 2, k)
    work = _Workspace.for_shape(n, k, u)
    assign = _nearest_centres(coords, centres, work).masked_fill_(~present, 0)
    # The windows whose assignments still change, and their points, terms and state, gathered anew
    # only when some reach a fixed point.
    active = torch.arange(n)
    moving = coords, terms, present, centres, assign
    for _ in range(KMEANS_ITERATIONS):
        at_coords, at_terms, at_present, at_centres, at_assign = moving
        sums = at_terms.new_zeros(len(active), 3, k).scatter_add_(2, at_assign[:, None].expand(-1, 3, -1), at_terms)
        counts = sums[:, 2:]
        # A cluster that lost all members keeps its centre (it is re-tried next round).
        at_centres = torch.where(counts > 0, sums[:, :2] / counts.clamp_min(1), at_centres)
        now = _nearest_centres(at_coords, at_centres, work).masked_fill_(~at_present, 0)
        changed = (now != at_assign).any(dim=1)
        moving = at_coords, at_terms, at_present, at_centres, now
        if not changed.all():
            fixed = active[~changed]
            centres[fixed], assign[fixed] = at_centres[~changed], now[~changed]
            active = active[changed]
            moving = tuple(t[changed] for t in moving)
            if not len(active):
                break
    centres[active], assign[active] = moving[3], moving[4]
    return centres, assign


def _kmeans(trajectories: torch.Tensor, points: torch.Tensor, present: torch.Tensor, weight: torch.Tensor | None,
            member: torch.Tensor, first: torch.Tensor, k: int) -> torch.Tensor:
    """Member-mean trajectories ``(N, k, H, 2)`` of K-means clusters of the draws ``(N, M, H, 2)``, whose
    endpoints are ``points[member]`` (:func:`_lloyd`, ``weight`` draws per point), point u first drawn
    as draw ``first[u]``."""
    centres, assign = _lloyd(points, present, weight, k)
    sums, counts = _cluster_means(trajectories, assign.gather(1, member), k)
    means = sums / counts.clamp_min(1)[..., None, None]
    # An empty final cluster (duplicate endpoints) takes the first draw of the point nearest its centre;
    # the distances only in the (few) windows with one.
    empty = (counts == 0).any(dim=1).nonzero().flatten()
    if len(empty):
        squared = _squared_distances(points[empty, :, 0], points[empty, :, 1], centres[empty, 0], centres[empty, 1])
        nearest = squared.masked_fill_(~present[empty, None, :], math.inf).argmin(dim=-1)
        fallback = trajectories[empty[:, None], first[empty].gather(1, nearest)]
        means[empty] = torch.where(counts[empty, :, None, None] > 0, means[empty], fallback)
    return means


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
    ``distinct`` endpoints (:func:`distinct_endpoints`), which must be integer cells: the same
    clusters, in fewer terms.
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
        present, weight = torch.ones(n, m, dtype=torch.bool), None
        member = first = torch.arange(m).expand(n, m)
    else:
        if tuple(distinct.member.shape) != (n, m):
            raise ValueError(f"reduce_samples: distinct endpoints of {tuple(distinct.member.shape)} draws "
                             f"for {(n, m)} draws")
        weight, member, first = distinct.counts.cpu(), distinct.member.cpu(), distinct.first.cpu()
        present = weight > 0
    points = trajectories[torch.arange(n)[:, None], first.clamp_max(m - 1), -1]  # (N, U, 2) distinct endpoints
    if distinct is not None and not torch.equal(points, points.round()):
        raise ValueError("reduce_samples: distinct endpoints must be integer cells (their count-weighted sums "
                         "are then the sums over the draws exactly)")
    picked = torch.empty(n, k, h, d, dtype=torch.float64)
    for lo in range(0, n, REDUCE_CHUNK):
        c = slice(lo, lo + REDUCE_CHUNK)
        picked[c] = _kmeans(trajectories[c], points[c], present[c], None if weight is None else weight[c], member[c],
                            first[c], k)
    return np.concatenate([deterministic[:, None], to_frame(picked.numpy())], axis=1)


def reduce_straight_lines(origin: np.ndarray, steps: np.ndarray, deterministic: np.ndarray, n_samples: int,
                          reduction: str) -> np.ndarray:
    """:func:`reduce_samples` of draws on straight lines, ``x_{i,t} = origin + t steps_i`` (constant-velocity
    draws, :func:`medirl.baselines.straight_lines`), of ``origin`` ``(N, 2)`` and ``steps`` ``(N, M, 2)``:
    ``(N, K, H, 2)``, H from ``deterministic`` ``(N, H, 2)``.

    Only the endpoints are clustered (computed as :func:`~medirl.baselines.straight_lines` computes them, so
    the clusters are those of the whole trajectories'), and a cluster's member-mean trajectory is the
    straight line to its mean endpoint, ``origin + (t / H) (mean endpoint - origin)``: the mean of
    straight lines from one origin is the straight line of their mean step."""
    horizon = deterministic.shape[1]
    if reduction == "none":
        return straight_lines(origin, steps[:, :n_samples], horizon)
    ends = (steps * float(horizon) + origin[:, None])[:, :, None]  # straight_lines' last step, (N, M, 1, 2)
    picked = reduce_samples(ends, deterministic[:, -1:], n_samples, reduction)[:, 1:, 0]  # (N, K - 1, 2)
    fraction = np.arange(1, horizon + 1, dtype=np.float64) / horizon
    lines = origin[:, None, None] + fraction[None, None, :, None] * (picked - origin[:, None])[:, :, None]
    return np.concatenate([deterministic[:, None], lines], axis=1)
