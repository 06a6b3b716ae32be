"""Forecasting from the learned reward.

Lattice timing (``medirl.lattice`` module docstring): one lattice move per 0.4 s
future sample, cell size = observed speed × dt, so the state after ``t`` moves is the
position at future sample ``t`` (t = 1..12) and a straight run of forward moves is
exactly constant velocity.

Deterministic forecast and its timing model (``PredictConfig.timing``)
----------------------------------------------------------------------
The spatial shape of the forecast is always the **expected path** of the learned
MaxEnt policy, ``m_t = sum_s D_t(s) · coords(s)`` (t = 0..12, ``m_0`` = the origin),
with ``D_t`` from :func:`medirl.mdp.state_distribution_per_step`. The timing model
decides *where along that path* the pedestrian is at future sample ``t``:

``expected_moves`` (default)
    the forecast at ``t`` lies at arc length ``ell_t = v · dt · sum_{tau < t} P_tau(move)``
    along the path, where ``P_tau(move) = sum_s D_tau(s) · (1 - pi_tau(stay | s))`` is the
    policy's probability of *not* taking the stay action at step ``tau`` and ``v · dt``
    is the observed step length ``|p_7 - p_6|``. Each move is one observed step; the
    learned stay probability is the model's slowing down / stopping. Why: the expected
    position ``m_t`` itself lags the truth (the average over a spread of rollouts that
    fan out sideways is shorter than any of them: 9.3 cells forward at t = 12 on zara1
    against 10.8 for the truth), whereas the number of moves is what the time-indexed
    lattice actually encodes as speed.
``median``
    per step ``t``, the geometric median of the ``oversample`` rollouts' positions
    (Weiszfeld iterations from their mean): the point with the least expected distance
    to the pedestrian under the policy, i.e. the forecast that minimises the expected
    displacement error at every step (the mean minimises the *squared* error, and a
    spread of rollouts that fans out sideways pulls it short); seeded like the samples.

Constant-velocity blend (``PredictConfig.cv_blend``, ``w``)
    after the timing model, the deterministic forecast becomes ``(1 - w) · f_t + w · c_t``
    per step, ``c_t = p_obs + t · (p_obs - p_prev)`` the constant-velocity forecast
    (:func:`medirl.baselines.constant_velocity`, in world metres). Why: the policy and constant
    velocity err differently (the policy bends and slows where its rewards say so, CV never
    does), so a convex mixture of two forecasts is never worse than the worse of the two in
    ADE and FDE (the norm is convex) and is a hedge where the rewards meet scenes unlike the
    training ones. This function takes ``w`` as a number: a setting, or with ``cv_blend: fit``
    the weight the run fitted on its validation windows (:mod:`medirl.blend`), which
    :attr:`medirl.record.RunRecord.forecast_variant` puts in its place.

Re-timing (:func:`retime`) walks the polyline ``m_0 .. m_12`` and extrapolates past its
end along the direction of its last non-degenerate segment (the heading +x when the
path has zero length), so a pedestrian whose policy keeps moving is never frozen at the
end of a short expected path. A straight forward-moving policy gives constant velocity
under both timing models.

Other outputs
-------------
* K sampled forecasts (``n_samples``, default 20): ``oversample`` policy rollouts from
  :func:`medirl.mdp.sample_paths` with a generator seeded by ``seed``, one lattice move
  per sample, reduced to K by :func:`medirl.sampling.reduce_samples` (``reduction``:
  ``none`` keeps the first K raw rollouts; the rollouts are not re-timed: re-timing an
  individual zig-zag rollout with the observed speed shortens it). The rollouts are clustered
  by their endpoints in metres and averaged in cells, and only the K - 1 representatives are
  mapped into metres (the mean commutes with that similarity map).
  One set of ``max(oversample, kde_samples)`` rollouts per window serves everything: the
  first ``oversample`` are reduced (and give the ``median`` timing), the first K are also kept
  as drawn (``raw_samples``: best-of-K without a reduction), and the first ``kde_samples``
  give the KDE-NLL of the truth (:func:`medirl.kde.kde_nll`; evaluation only, it reads the future).
* ``move_accuracy`` per window (evaluation only, it reads the future): the fraction
  of the 12 steps at which the most probable action ``argmax_a pi_t(a | s_t)`` in the
  demonstrated (projected) state ``s_t`` equals the demonstrated projected action.

The rollouts' uniforms are drawn per chunk of ``CHUNK`` windows, and the windows are forecast in
blocks of ``BLOCK`` (each with its share of the chunk's uniforms, so the draws do not depend on the
block size): a 24 000-window test set never holds more than one block's ``(windows, H, S, A)``
policy. With the ``median`` timing, which reads the policy only where rollouts from the start go,
that policy is computed at the states a rollout can reach by each step alone
(:func:`medirl.reachable.start_policy`, 55 % of the table on the default lattice); the other
timings need the whole table (:func:`medirl.mdp.soft_value_iteration`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from medirl.baselines import constant_velocity
from medirl.features import compute_features
from medirl.footprint import FORECAST_CHUNK, release_freed_memory
from medirl.forecasts import Forecast
from medirl.kde import kde_nll_of_counts
from medirl.lattice import ACTIONS, HORIZON, Lattice, expert_states, window_geometry
from medirl.mdp import (policy_rows, rollout_thresholds, sample_paths, soft_value_iteration,
                        state_distribution_per_step)
from medirl.reachable import ReachablePlan, start_policy
from medirl.model import RewardNet
from medirl.sampling import distinct_endpoints, reduce_samples
from medirl.variant import Variant

if TYPE_CHECKING:
    from medirl.data.windows import Windows
    from medirl.scene import SceneMaps

__all__ = ["forecast", "retime"]

CHUNK = FORECAST_CHUNK
"""Windows per draw of the rollouts' uniforms (:data:`medirl.footprint.FORECAST_CHUNK`)."""

BLOCK = 32
"""Windows forecast together: a block's (windows, H, S, A) policy (19 MB at 495 states and 25 moves)
and its rollouts stay near the cache instead of streaming a chunk's through memory."""

STAY = 0
"""Index of the stay action in :data:`medirl.lattice.ACTIONS`."""
assert tuple(ACTIONS[STAY]) == (0, 0), "the stay action must be ACTIONS[0]"

DEGENERATE = 1e-9
"""Segment length (cells) below which a path segment has no direction."""


def retime(curve: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``arc`` along polylines ``curve``.

    Args:
        curve: ``(N, P, 2)`` vertices, ``curve[:, 0]`` the start (P >= 2).
        arc: ``(N, T)`` arc lengths >= 0 in the units of ``curve``.

    Returns:
        ``(N, T, 2)``: the point at arc length ``arc[n, t]`` from ``curve[n, 0]`` along the
        segments; beyond the polyline's length, its end plus the excess along the unit
        direction of its last segment longer than :data:`DEGENERATE` (+x if none is).
    """
    n, p, _ = curve.shape
    if p < 2 or arc.shape[0] != n or arc.ndim != 2:
        raise ValueError(f"retime: need curve (N, P>=2, 2) and arc (N, T), got {curve.shape} and {arc.shape}")
    if (arc < 0).any():
        raise ValueError("retime: arc lengths must be >= 0")
    seg = np.diff(curve, axis=1)  # (N, P-1, 2)
    seg_len = np.linalg.norm(seg, axis=-1)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(seg_len, axis=1)], axis=1)  # (N, P)
    rows = np.arange(n)
    moving = seg_len > DEGENERATE
    last = p - 2 - np.argmax(moving[:, ::-1], axis=1)
    direction = seg[rows, last] / np.maximum(seg_len[rows, last], DEGENERATE)[:, None]
    direction[~moving.any(axis=1)] = (1.0, 0.0)
    # Segment k holds arc lengths [cum_k, cum_{k+1}]; the last segment also takes the overshoot.
    k = np.clip((cum[:, None, :] <= arc[:, :, None]).sum(axis=-1) - 1, 0, p - 2)  # (N, T)
    r = rows[:, None]
    frac = np.clip((arc - cum[r, k]) / np.maximum(seg_len[r, k], DEGENERATE), 0.0, 1.0)
    on_curve = curve[r, k] + frac[..., None] * seg[r, k]
    beyond = curve[:, -1, None, :] + (arc - cum[:, -1:])[..., None] * direction[:, None, :]
    return np.where((arc <= cum[:, -1:])[..., None], on_curve, beyond)


def _expected_moves(distribution: torch.Tensor, log_policy: torch.Tensor, coords: torch.Tensor,
                    step_cells: np.ndarray) -> np.ndarray:
    """Deterministic forecast of the ``expected_moves`` timing in cell coordinates ``(n, H, 2)``
    from the per-step state distribution (module docstring)."""
    path = (distribution.double() @ coords).cpu().numpy()  # (n, H+1, 2), path[:, 0] = origin
    p_move = (distribution[:, :-1].double() * (1.0 - log_policy[..., STAY].double().exp())).sum(dim=-1)
    moves = torch.cumsum(p_move, dim=1).clamp_min(0.0).cpu().numpy()  # (n, H) expected moves by t
    return retime(path, moves * step_cells[:, None])


WEISZFELD_ITERATIONS = 20
"""Weiszfeld steps of :func:`geometric_median` (from the mean; 20 move the median by < 1e-3 cells)."""


def state_counts(states: torch.Tensor, n_states: int) -> torch.Tensor:
    """float64 ``(N, H, S)``: how many of the rollouts ``states`` ``(N, M, H)`` are in each state at each step."""
    n, m, h = states.shape
    return torch.zeros(n, h, n_states, dtype=torch.float64, device=states.device).scatter_add_(
        2, states.transpose(1, 2), torch.ones(1, 1, 1, dtype=torch.float64, device=states.device).expand(n, h, m))


def geometric_median(counts: torch.Tensor, coords: torch.Tensor) -> np.ndarray:
    """Per-step geometric median ``(N, H, 2)`` of rollouts on a lattice whose states lie at ``coords``
    ``(S, 2)``, given as their :func:`state_counts` ``(N, H, S)`` (Weiszfeld 1937); every step
    counts at least one rollout.

    ``y <- sum_m x_m / |x_m - y| / sum_m 1 / |x_m - y|``, started from the mean; the
    distances are floored at 1e-9 so a median that lands on a draw stays finite. The sums run
    over the distinct states each step's rollouts visit, each weighted by how many rollouts
    are there, not over every rollout: the same iteration in fewer terms, in float64. The
    visited states are laid out step by step (row-major), so each step's terms are one
    contiguous segment: its median is repeated over the segment (``np.repeat``) and its sums are
    segment sums (``np.add.reduceat``), three times faster than a gather and ``bincount`` per term.

    Raises:
        ValueError: when a step counts no rollout (its median is undefined).
    """
    n, h, n_states = counts.shape
    coords = coords.cpu().numpy().astype(np.float64)
    flat = counts.reshape(-1).cpu().numpy()
    visited = np.flatnonzero(flat != 0)  # (row, state) of each visited state, row-major
    weight, state = flat[visited], visited % n_states
    start = np.searchsorted(visited, np.arange(n * h) * n_states)  # where each row's segment begins
    per_row = np.diff(start, append=len(visited))
    if (per_row == 0).any():  # an empty segment's reduceat would read the next row's first term
        raise ValueError("geometric_median: a step with no rollout in any state")
    x, y = coords[state, 0], coords[state, 1]
    total = np.add.reduceat(weight, start)
    median_x, median_y = np.add.reduceat(weight * x, start) / total, np.add.reduceat(weight * y, start) / total
    for _ in range(WEISZFELD_ITERATIONS):
        dx, dy = x - np.repeat(median_x, per_row), y - np.repeat(median_y, per_row)
        squared = np.add(dx * dx, dy * dy, out=dx)
        distance = np.maximum(np.sqrt(squared, out=squared), 1e-9, out=squared)
        coefficient = np.divide(weight, distance, out=distance)
        total = np.add.reduceat(coefficient, start)
        median_x = np.add.reduceat(x * coefficient, start) / total
        median_y = np.add.reduceat(y * coefficient, start) / total
    return np.stack([median_x, median_y], axis=1).reshape(n, h, 2)


def forecast(net: RewardNet, variant: Variant, lattice: Lattice, windows: "Windows", seed: int,
             device: torch.device, scene_maps: "SceneMaps | None" = None) -> Forecast:
    """Deterministic, sampled and move-accuracy forecasts of ``windows`` (module docstring).

    ``lattice`` is the variant's, built once per run (:attr:`medirl.train.TrainedModel.lattice`);
    ``scene_maps`` (:func:`medirl.scene.load_scene_maps`) feeds the ``scene`` channels."""
    next_state = lattice.next_state.to(device)
    coords = torch.from_numpy(lattice.coords.astype(np.float64)).to(device)
    start = torch.zeros(lattice.n_states, device=device)
    start[lattice.start_index] = 1.0
    generator = torch.Generator(device=device).manual_seed(seed)
    cfg = variant.predict
    k = cfg.n_samples
    n_draws = max(cfg.draws, cfg.kde_samples)
    # The median timing reads the policy only where rollouts from the start go (medirl.reachable).
    plan = ReachablePlan.build(next_state, lattice.start_index, HORIZON) if cfg.timing == "median" else None
    means, samples, raw, nll, accuracy = [], [], [], [], []
    net.eval()
    for _, chunk in windows.chunks(CHUNK):
        # One draw of uniforms per chunk; its windows are rolled out block by block (each block's
        # policy and rollouts stay in cache), with the block's share of the uniforms.
        release_freed_memory()  # the previous chunk's temporaries (medirl.footprint.release_freed_memory)
        thresholds = rollout_thresholds(HORIZON, len(chunk) * n_draws, generator, device)
        for rows, part in chunk.chunks(BLOCK):
            block_thresholds = thresholds[:, rows.start * n_draws:rows.stop * n_draws]
            geometry = window_geometry(part, variant.lattice)  # once per block: features, expert path, world frame
            features, _ = compute_features(part, lattice, geometry, variant.features, scene_maps=scene_maps)
            with torch.no_grad():
                reward, action_reward = net.rewards(torch.from_numpy(features).to(device))
                policy = (start_policy(reward, plan, variant.train.gamma, action_reward) if plan is not None
                          else soft_value_iteration(reward, next_state, HORIZON, variant.train.gamma, action_reward))
                start_state = torch.full((len(part),), lattice.start_index, dtype=torch.long, device=device)
                paths = sample_paths(policy, next_state, start_state, n_draws,
                                     thresholds=block_thresholds)[:, :, 1:]  # (n, draws, H)
                drawn = paths[:, :cfg.draws]  # (n, oversample, H) the rollouts that are reduced
                drawn_counts = state_counts(drawn, lattice.n_states)
                # The KDE draws are the first kde_samples: the reduced ones counted once, plus the rest.
                kde_counts = (drawn_counts + state_counts(paths[:, cfg.draws:cfg.kde_samples], lattice.n_states)
                              if cfg.kde_samples >= cfg.draws else state_counts(paths[:, :cfg.kde_samples], lattice.n_states))
                # The KDE in lattice cells, over the states the rollouts visit (medirl.kde: the same numbers
                # as over every draw in metres).
                nll.append(kde_nll_of_counts(kde_counts, coords, geometry.to_cells(part.fut[..., :2]),
                                             scale=geometry.cell_size))
                if cfg.timing == "median":  # from the rollouts alone: no forward pass needed
                    mean_cells = geometric_median(drawn_counts, coords)
                else:
                    # Observed step |p_7 - p_6| in cells (1 / cell_scale unless min_cell_size clamps the cell).
                    step_cells = np.linalg.norm(part.obs[:, -1, :2] - part.obs[:, -2, :2], axis=-1) / geometry.cell_size
                    distribution = state_distribution_per_step(policy, next_state, start)  # (n, H+1, S)
                    mean_cells = _expected_moves(distribution, policy, coords, step_cells)
                states, actions = (torch.from_numpy(a).to(device) for a in expert_states(part, lattice, geometry))
                window = torch.arange(len(part), device=device)[:, None]
                steps = torch.arange(HORIZON, device=device)[None, :]
                best_action = policy_rows(policy, window, steps, states[:, :HORIZON]).argmax(dim=-1)  # (n, H)
                accuracy.append((best_action == actions).double().mean(dim=1).cpu().numpy())
            mean_world = geometry.to_world(mean_cells)
            if cfg.cv_blend:
                mean_world = (1.0 - cfg.cv_blend) * mean_world + cfg.cv_blend * constant_velocity(part.obs, HORIZON)
            means.append(mean_world)
            # Clustered by their end states and averaged in cells; only the representatives are mapped
            # into the world (medirl.sampling.reduce_samples).
            # (n, oversample, H, 2); a flat index_select gathers faster than advanced indexing.
            drawn_cells = coords.index_select(0, drawn.reshape(-1)).reshape(drawn.shape + (2,)).cpu()
            samples.append(reduce_samples(drawn_cells, mean_world, k, cfg.reduction, to_frame=geometry.to_world,
                                          distinct=distinct_endpoints(drawn[:, :, -1], lattice.n_states)))
            raw.append(geometry.to_world(drawn_cells[:, :k].numpy()))
    if not means:
        empty = np.zeros((0, k, HORIZON, 2))
        return Forecast(np.zeros((0, HORIZON, 2)), empty, empty, np.zeros(0), np.zeros(0))
    return Forecast(mean=np.concatenate(means), samples=np.concatenate(samples), raw_samples=np.concatenate(raw),
                    kde_nll=np.concatenate(nll), move_accuracy=np.concatenate(accuracy))
