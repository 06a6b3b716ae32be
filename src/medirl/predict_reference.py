"""The plain forecast: :func:`medirl.predict.forecast` written draw by draw (tests and benchmark only).

The same definition as :mod:`medirl.predict`, in its most direct form, for two uses:

* the test suite compares :func:`medirl.predict.forecast` with :func:`reference_forecast`, and
  :func:`medirl.scoring.baseline_forecast` with :func:`reference_baseline_forecast` (the same
  draws, forecasts and scores, to rounding);
* ``python -m medirl.bench forecast`` times both on real windows, so the speed-up of the
  forecast is measured in one run on one machine, not asserted.

What is plain here, against :mod:`medirl.predict`:

* rollouts (:func:`counting_sample_paths`): the inverse-CDF action of every rollout by comparing
  its uniform with each of the A - 1 cumulative probabilities of its row, over the cumulative
  policy of every (window, state) row (not only the occupied ones), a whole chunk at a time;
* the geometric median (:func:`plain_geometric_median`): scatter and ``index_add`` sums over
  each step's visited states;
* the KDE-NLL: :func:`medirl.kde.kde_nll` over every draw, not over counted states;
* the K-means (:func:`plain_kmeans`): Lloyd's algorithm over every draw's endpoint by
  ``torch.cdist``, every distance recomputed in every iteration (no early stop), in chunks of
  256 windows;
* a whole chunk of :data:`medirl.predict.CHUNK` windows at a time, not blocks.

This is the forecast as it was before those changes, except that the K-means ran in metres
(``torch.cdist`` of rotated coordinates, whose rounding broke the lattice's frequent ties at
random) and here runs in cells like :mod:`medirl.sampling`.

The features, the reward network, soft value iteration and the move accuracy are the ones of
:mod:`medirl.predict` (timed in ``python -m medirl.bench``'s other lines).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from medirl.baselines import constant_velocity, straight_lines
from medirl.features import compute_features
from medirl.forecasts import Forecast
from medirl.kde import kde_nll
from medirl.lattice import HORIZON, Lattice, expert_states, window_geometry
from medirl.mdp import rollout_thresholds, soft_value_iteration, state_distribution_per_step
from medirl.model import RewardNet
from medirl.predict import CHUNK, WEISZFELD_ITERATIONS, _expected_moves
from medirl.sampling import KMEANS_ITERATIONS
from medirl.scoring import CHUNK as BASELINE_CHUNK
from medirl.variant import Variant

if TYPE_CHECKING:
    from medirl.baselines import BaselineSpec
    from medirl.data.windows import Windows
    from medirl.scene import SceneMaps

__all__ = ["counting_sample_paths", "plain_geometric_median", "plain_kmeans", "reference_baseline_forecast",
           "reference_forecast"]

PLAIN_REDUCE_CHUNK = 256
"""Windows clustered together by :func:`plain_kmeans`."""


def counting_sample_paths(log_policy: torch.Tensor, next_state: torch.Tensor, start_state: torch.Tensor,
                          n_samples: int, thresholds: torch.Tensor) -> torch.Tensor:
    """``(B, n_samples, H + 1)`` rollouts of :func:`medirl.mdp.sample_paths` for the same ``thresholds``:
    the action is the number of ``a < A - 1`` with ``F_t(a | s) < u``, counted one action at a time."""
    batch, horizon, n_states, n_actions = log_policy.shape
    row_base = torch.arange(batch).repeat_interleave(n_samples) * n_states
    flat_next = next_state.reshape(-1)
    path = torch.empty(horizon + 1, batch * n_samples, dtype=torch.long)
    state = path[0] = start_state.reshape(batch).repeat_interleave(n_samples)
    for t in range(horizon):
        cumulative = log_policy[:, t].exp().cumsum(dim=-1)
        columns = (cumulative / cumulative[..., -1:]).reshape(-1, n_actions).t().contiguous()  # (A, B * S)
        rows = row_base + state
        action = (columns[0].index_select(0, rows) < thresholds[t]).to(torch.uint8)
        for a in range(1, n_actions - 1):
            action += columns[a].index_select(0, rows) < thresholds[t]
        state = path[t + 1] = flat_next.index_select(0, state * n_actions + action)
    return path.t().view(batch, n_samples, horizon + 1)


def plain_geometric_median(states: torch.Tensor, coords: torch.Tensor) -> np.ndarray:
    """Per-step geometric median ``(N, H, 2)`` of rollouts ``states`` ``(N, M, H)`` on a lattice whose
    states lie at ``coords`` ``(S, 2)``: Weiszfeld's iteration over each step's visited states
    weighted by their rollouts, from the mean, :data:`medirl.predict.WEISZFELD_ITERATIONS` times."""
    n, m, h = states.shape
    flat = states.transpose(1, 2).reshape(n * h, m)
    coords = coords.double()
    counts = coords.new_zeros(n * h, len(coords)).scatter_add_(1, flat, coords.new_ones(n * h, m))
    row, state = counts.nonzero(as_tuple=True)
    weight, points = counts[row, state], coords[state]
    median = counts @ coords / m
    for _ in range(WEISZFELD_ITERATIONS):
        coefficient = weight / (points - median[row]).norm(dim=-1).clamp_min_(1e-9)
        numerator = coords.new_zeros(n * h, 2).index_add_(0, row, points * coefficient[:, None])
        median = numerator / coords.new_zeros(n * h).index_add_(0, row, coefficient)[:, None]
    return median.reshape(n, h, 2).numpy()


def plain_kmeans(trajectories: torch.Tensor, k: int) -> torch.Tensor:
    """Member-mean trajectories ``(N, k, H, 2)`` of Lloyd's K-means of the draws' endpoints
    (:mod:`medirl.sampling`'s seeding, empty-cluster and tie rules) over every draw, all
    :data:`medirl.sampling.KMEANS_ITERATIONS` iterations, distances by ``torch.cdist`` (exact on
    the integer cells of the seeding and the first assignment)."""
    n, m, h, _ = trajectories.shape
    rows = torch.arange(n)[:, None]
    end = trajectories[:, :, -1]

    def cluster_sums(values: torch.Tensor, assign: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = values.shape[-1]
        sums = values.new_zeros(n, k, f).scatter_add_(1, assign[..., None].expand(-1, -1, f), values)
        return sums, values.new_zeros(n, k).scatter_add_(1, assign, torch.ones_like(assign, dtype=values.dtype))

    first = (end - end.mean(dim=1, keepdim=True)).norm(dim=-1).argmin(dim=1)
    chosen = [first]
    nearest = (end - end[rows[:, 0], first][:, None]).norm(dim=-1)
    for _ in range(1, k):
        chosen.append(nearest.argmax(dim=1))
        nearest = torch.minimum(nearest, (end - end[rows[:, 0], chosen[-1]][:, None]).norm(dim=-1))
    centres = end[rows, torch.stack(chosen, dim=1)]
    for _ in range(KMEANS_ITERATIONS):
        sums, counts = cluster_sums(end, torch.cdist(end, centres).argmin(dim=-1))
        centres = torch.where(counts[..., None] > 0, sums / counts.clamp_min(1)[..., None], centres)
    sums, counts = cluster_sums(trajectories.reshape(n, m, h * 2), torch.cdist(end, centres).argmin(dim=-1))
    fallback = trajectories[rows, torch.cdist(centres, end).argmin(dim=-1)].reshape(n, k, h * 2)
    return torch.where(counts[..., None] > 0, sums / counts.clamp_min(1)[..., None], fallback).reshape(n, k, h, 2)


def reference_forecast(net: RewardNet, variant: Variant, lattice: Lattice, windows: "Windows", seed: int,
                       scene_maps: "SceneMaps | None" = None) -> Forecast:
    """:func:`medirl.predict.forecast` (CPU), written draw by draw (module docstring)."""
    next_state = lattice.next_state
    coords = torch.from_numpy(lattice.coords.astype(np.float64))
    start = torch.zeros(lattice.n_states)
    start[lattice.start_index] = 1.0
    generator = torch.Generator().manual_seed(seed)
    cfg = variant.predict
    k = cfg.n_samples
    n_draws = max(cfg.draws, cfg.kde_samples)
    means, samples, raw, nll, accuracy = [], [], [], [], []
    net.eval()
    for _, part in windows.chunks(CHUNK):
        geometry = window_geometry(part, variant.lattice)
        features, _ = compute_features(part, lattice, geometry, variant.features, scene_maps=scene_maps)
        step_cells = np.linalg.norm(part.obs[:, -1, :2] - part.obs[:, -2, :2], axis=-1) / geometry.cell_size
        with torch.no_grad():
            reward, action_reward = net.rewards(torch.from_numpy(features))
            log_policy = soft_value_iteration(reward, next_state, HORIZON, variant.train.gamma, action_reward)
            start_state = torch.full((len(part),), lattice.start_index, dtype=torch.long)
            thresholds = rollout_thresholds(HORIZON, len(part) * n_draws, generator)
            paths = counting_sample_paths(log_policy, next_state, start_state, n_draws, thresholds)[:, :, 1:]
            drawn_cells = coords[paths[:, :cfg.draws]]  # (n, oversample, H, 2)
            nll.append(kde_nll(coords.float()[paths[:, :cfg.kde_samples]], geometry.to_cells(part.fut[..., :2]),
                               scale=geometry.cell_size))
            if cfg.timing == "median":
                mean_cells = plain_geometric_median(paths[:, :cfg.draws], coords)
            else:
                distribution = state_distribution_per_step(log_policy, next_state, start)
                mean_cells = _expected_moves(distribution, log_policy, coords, step_cells)
            states, actions = (torch.from_numpy(a) for a in expert_states(part, lattice, geometry))
            best_action = log_policy[torch.arange(len(part))[:, None], torch.arange(HORIZON)[None, :],
                                     states[:, :HORIZON]].argmax(dim=-1)
            accuracy.append((best_action == actions).double().mean(dim=1).numpy())
        mean_world = geometry.to_world(mean_cells)
        if cfg.cv_blend:
            mean_world = (1.0 - cfg.cv_blend) * mean_world + cfg.cv_blend * constant_velocity(part.obs, HORIZON)
        means.append(mean_world)
        if cfg.reduction == "none":
            samples.append(geometry.to_world(drawn_cells[:, :k].numpy()))
        else:
            picked = torch.cat([plain_kmeans(drawn_cells[lo:lo + PLAIN_REDUCE_CHUNK], k - 1)
                                for lo in range(0, len(part), PLAIN_REDUCE_CHUNK)])
            samples.append(np.concatenate([mean_world[:, None], geometry.to_world(picked.numpy())], axis=1))
        raw.append(geometry.to_world(drawn_cells[:, :k].numpy()))
    return Forecast(mean=np.concatenate(means), samples=np.concatenate(samples), raw_samples=np.concatenate(raw),
                    kde_nll=np.concatenate(nll), move_accuracy=np.concatenate(accuracy))


def reference_baseline_forecast(entry: "BaselineSpec", train: "Windows", test: "Windows", sampler: Mapping[str, Any],
                                seed: int) -> Forecast:
    """:func:`medirl.scoring.baseline_forecast` of a stochastic baseline with :func:`plain_kmeans`
    (in metres) as its reduction."""
    kind = entry.kind_spec
    mean = kind.forecast(test.obs, horizon=test.fut.shape[1])
    k, draws, n_kde = sampler["n_samples"], sampler["draws"], sampler["kde_samples"]
    samples, raw, nll = [], [], []
    for i, (rows, part) in enumerate(test.chunks(BASELINE_CHUNK)):
        steps, _ = kind.draws(train, part, max(draws, n_kde), (seed, i), entry)
        trajectories = straight_lines(part.obs[:, -1, :2].astype(np.float64), steps, test.fut.shape[1])
        drawn = torch.from_numpy(np.ascontiguousarray(trajectories[:, :draws]))
        if (kind.reduction or sampler["reduction"]) == "none":
            samples.append(trajectories[:, :k].copy())
        else:
            picked = torch.cat([plain_kmeans(drawn[lo:lo + PLAIN_REDUCE_CHUNK], k - 1)
                                for lo in range(0, len(part), PLAIN_REDUCE_CHUNK)])
            samples.append(np.concatenate([mean[rows][:, None], picked.numpy()], axis=1))
        raw.append(trajectories[:, :k].copy())
        nll.append(kde_nll(trajectories[:, :n_kde], part.fut[..., :2]))
    nan = np.full(len(test), np.nan)
    return Forecast(mean=mean, samples=np.concatenate(samples), raw_samples=np.concatenate(raw),
                    kde_nll=np.concatenate(nll), move_accuracy=nan)
