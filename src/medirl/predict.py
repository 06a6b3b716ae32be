"""Forecasting from the learned reward.

Timing model (``medirl.features`` module docstring): one lattice move per 0.4 s
future sample, cell size = observed speed × dt, so the state after ``t`` moves is the
position at future sample ``t`` (t = 1..12) and a straight run of forward moves is
exactly constant velocity.

* Deterministic forecast: the expected position at each future step,
  ``mean_t = sum_s D_t(s) · world(s)``, with ``D_t`` from
  :func:`medirl.mdp.state_distribution_per_step` (start = the origin cell) and
  ``world(s) = origin + cell_size · R · coords(s)``.
* K sampled forecasts (``n_samples``, default 20): policy rollouts from
  :func:`medirl.mdp.sample_paths` with a generator seeded by ``seed``, mapped to
  the world the same way (for best-of-K metrics).
* ``move_accuracy`` per window (evaluation only, it reads the future): the fraction
  of the 12 steps at which the most probable action ``argmax_a pi_t(a | s_t)`` in the
  demonstrated (projected) state ``s_t`` equals the demonstrated projected action.

Windows are processed in chunks of ``CHUNK`` so a 24 000-window test set never holds
more than one chunk's ``(windows, H, S, A)`` policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from medirl.features import HORIZON, build_lattice, compute_features, expert_states, window_geometry
from medirl.mdp import sample_paths, soft_value_iteration, state_distribution_per_step
from medirl.variant import check, parse_config

if TYPE_CHECKING:
    from medirl.data.windows import Windows
    from medirl.model import RewardNet
    from medirl.variant import Variant

__all__ = ["PredictConfig", "Forecast", "forecast"]

CHUNK = 512
"""Windows per forward pass."""


@dataclass(frozen=True)
class PredictConfig:
    """Forecasting settings."""

    n_samples: int = 20
    """Sampled forecasts per window (best-of-K metrics; the benchmark uses K = 20)."""

    def __post_init__(self) -> None:
        check(self.n_samples >= 1, "n_samples", f"must be >= 1, got {self.n_samples}")

    @classmethod
    def from_dict(cls, d: dict, where: str = "predict") -> "PredictConfig":
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class Forecast:
    """Forecasts for N windows, world metres (x, y)."""

    mean: np.ndarray
    """float64 (N, 12, 2) expected position at each future step."""
    samples: np.ndarray
    """float64 (N, K, 12, 2) sampled forecasts."""
    move_accuracy: np.ndarray
    """float64 (N,) next-move accuracy along the demonstrated path."""


def forecast(net: "RewardNet", variant: "Variant", windows: "Windows", seed: int, device: torch.device) -> Forecast:
    """Deterministic, sampled and move-accuracy forecasts of ``windows`` (module docstring)."""
    lattice = build_lattice(variant.lattice)
    next_state = lattice.next_state.to(device)
    coords = torch.from_numpy(lattice.coords.astype(np.float64)).to(device)
    start = torch.zeros(lattice.n_states, device=device)
    start[lattice.start_index] = 1.0
    generator = torch.Generator(device=device).manual_seed(seed)
    k = variant.predict.n_samples
    means, samples, accuracy = [], [], []
    net.eval()
    for lo in range(0, len(windows), CHUNK):
        part = windows.take(np.arange(lo, min(lo + CHUNK, len(windows))))
        features, _ = compute_features(part, lattice, variant.features)
        geometry = window_geometry(part, variant.lattice)
        with torch.no_grad():
            reward = net(torch.from_numpy(features).to(device))
            log_policy = soft_value_iteration(reward, next_state, HORIZON, variant.train.gamma)
            distribution = state_distribution_per_step(log_policy, next_state, start)  # (n, H+1, S)
            mean_cells = (distribution[:, 1:].double() @ coords).cpu().numpy()  # (n, H, 2)
            start_state = torch.full((len(part),), lattice.start_index, dtype=torch.long, device=device)
            paths = sample_paths(log_policy, next_state, start_state, k, generator)[:, :, 1:]  # (n, K, H)
            path_cells = coords[paths].cpu().numpy()  # (n, K, H, 2)
            states, actions = (torch.from_numpy(a).to(device) for a in expert_states(part, lattice, geometry))
            rows = torch.arange(len(part), device=device)[:, None]
            steps = torch.arange(HORIZON, device=device)[None, :]
            best_action = log_policy[rows, steps, states[:, :HORIZON]].argmax(dim=-1)  # (n, H)
            accuracy.append((best_action == actions).double().mean(dim=1).cpu().numpy())
        means.append(geometry.to_world(mean_cells))
        samples.append(geometry.to_world(path_cells))
    if not means:
        return Forecast(np.zeros((0, HORIZON, 2)), np.zeros((0, k, HORIZON, 2)), np.zeros(0))
    return Forecast(mean=np.concatenate(means), samples=np.concatenate(samples), move_accuracy=np.concatenate(accuracy))
