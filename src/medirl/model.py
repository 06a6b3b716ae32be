"""Reward networks ``R = g(phi, theta)`` (Wulfmeier et al. 2015, Sec. 3; Fahad et al. 2018).

Two architectures, chosen by ``ModelConfig.architecture``:

``dense`` (the paper's, default)
    input = the window's state features -> hidden ``hidden_sizes`` (4096 -> 2048) ->
    one reward per state (S outputs), activation after every hidden layer.
    The input is the per-state feature map pooled onto a coarser grid: the lattice is
    cut into blocks of ``dense_pool`` × ``dense_pool`` cells and each channel is
    averaged per block, then flattened (blocks × channels). ``dense_pool = 1`` feeds
    the full S × C map. Why pool: with S ≈ 200 states and C ≈ 32 channels the full
    map has ~6 000 inputs, and a 6 000 × 4096 first layer alone is 25 M weights, which
    makes the paper-width network too slow to train on a laptop CPU; blocks of 3 × 3
    cells keep ~800 inputs while every hidden and output layer keeps the paper's width.
``cellwise`` (Wulfmeier's fully convolutional net with 1 × 1 kernels)
    the same MLP ``C -> hidden_sizes -> 1`` applied to every state's feature vector.
    Cheap only at small widths (e.g. ``[64, 32]``): its cost scales with S × width².

Move reward (``ModelConfig.action_reward``)
    a head on the start state's input giving one reward ``r(a)`` per move, the
    ``action_reward`` of :func:`medirl.mdp.soft_value_iteration`.

Both architectures normalise the input with per-channel mean and standard deviation of the training
features, held as buffers (``feature_mean``, ``feature_std``) so they travel in the
state dict and load with ``torch.load(weights_only=True)``. Pooling with weights that
sum to one commutes with that affine normalisation, so the network pools first
(:meth:`RewardNet.reduce`, cheaper) and normalises the pooled values
(:meth:`RewardNet.normalise`); training stores the reduced inputs once.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from medirl.settings import ACTIVATIONS, ModelConfig

__all__ = ["RewardNet", "build_reward_net", "pooling_matrix"]

ACTIVATION_LAYERS = {"relu": nn.ReLU, "leaky_relu": nn.LeakyReLU}
"""``ModelConfig.activation`` name -> torch layer."""
assert tuple(ACTIVATION_LAYERS) == ACTIVATIONS, "one torch layer per activation name of medirl.settings"


def pooling_matrix(state_coords: np.ndarray, block: int) -> torch.Tensor:
    """``(B, S)`` float32 matrix averaging the states of each ``block`` × ``block`` cell block.

    Blocks tile the lattice from its lowest (i, j) corner; rows sum to one.
    """
    shifted = state_coords - state_coords.min(axis=0)
    block_xy = shifted // block
    n_cols = int(block_xy[:, 1].max()) + 1
    block_id = block_xy[:, 0] * n_cols + block_xy[:, 1]
    _, block_index = np.unique(block_id, return_inverse=True)
    member = np.zeros((block_index.max() + 1, len(state_coords)), dtype=np.float32)
    member[block_index, np.arange(len(state_coords))] = 1.0
    return torch.from_numpy(member / member.sum(axis=1, keepdims=True))


def _mlp(n_in: int, hidden: tuple[int, ...], n_out: int, activation: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(n_in, width), activation()]
        n_in = width
    layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


ACTION_HEAD_WIDTH = 32
"""Hidden width of the move-reward head (``ModelConfig.action_reward``)."""


class RewardNet(nn.Module):
    """Per-window reward over the lattice states from per-state features (module docstring)."""

    def __init__(self, cfg: ModelConfig, n_channels: int, state_coords: np.ndarray, n_actions: int | None) -> None:
        super().__init__()
        self.architecture = cfg.architecture
        self.n_states = len(state_coords)
        self.n_channels = n_channels
        self.register_buffer("feature_mean", torch.zeros(n_channels))
        self.register_buffer("feature_std", torch.ones(n_channels))
        activation = ACTIVATION_LAYERS[cfg.activation]
        start = np.flatnonzero((np.asarray(state_coords) == 0).all(axis=1))
        if len(start) != 1:
            raise ValueError("state_coords must contain the start cell (0, 0) exactly once")
        if cfg.architecture == "dense":
            self.register_buffer("pool", pooling_matrix(state_coords, cfg.dense_pool))
            self.body = _mlp(self.pool.shape[0] * n_channels, cfg.hidden_sizes, self.n_states, activation)
            # The block that holds the start cell: the head reads the start's (pooled) input.
            self.start_row = int(self.pool[:, int(start[0])].argmax())
        else:
            self.register_buffer("pool", None)
            self.body = _mlp(n_channels, cfg.hidden_sizes, 1, activation)
            self.start_row = int(start[0])
        self.action_head: nn.Sequential | None = None
        if cfg.action_reward:
            if n_actions is None:
                raise ValueError("action_reward needs the lattice's number of moves (n_actions)")
            # Built after the body, so the body's initialisation does not depend on this option.
            self.action_head = _mlp(n_channels, (ACTION_HEAD_WIDTH,), n_actions, activation)
            # Zero last layer: training starts from no move preference (the state reward alone).
            nn.init.zeros_(self.action_head[-1].weight)
            nn.init.zeros_(self.action_head[-1].bias)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Features ``(N, S, C)`` -> state reward ``(N, S)``."""
        return self.reward_from_encoded(self.normalise(self.reduce(features)))

    def rewards(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Features ``(N, S, C)`` -> state reward ``(N, S)`` and move reward ``(N, A)`` (None without
        its head), the arguments of :func:`medirl.mdp.soft_value_iteration`."""
        encoded = self.normalise(self.reduce(features))
        return self.reward_from_encoded(encoded), self.action_reward_from_encoded(encoded)

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Store training-set channel statistics; a constant channel (std 0) is only centred."""
        self.feature_mean.copy_(mean)
        self.feature_std.copy_(torch.where(std > 1e-8, std, torch.ones_like(std)))

    def reduce(self, features: torch.Tensor) -> torch.Tensor:
        """Raw features ``(N, S, C)`` -> raw network input: dense ``(N, B, C)`` block means, cellwise unchanged."""
        if features.shape[1:] != (self.n_states, self.n_channels):
            raise ValueError(f"features have shape {tuple(features.shape[1:])} per window, "
                             f"the network expects ({self.n_states}, {self.n_channels})")
        if self.pool is None:
            return features
        return torch.einsum("bs,nsc->nbc", self.pool, features)

    def normalise(self, reduced: torch.Tensor) -> torch.Tensor:
        """Per-channel standardisation of :meth:`reduce`'s output (last axis = channels)."""
        return (reduced - self.feature_mean) / self.feature_std

    def normalise_(self, reduced: torch.Tensor) -> torch.Tensor:
        """:meth:`normalise` in place (the same operations, so the same numbers), for inputs the caller owns."""
        return reduced.sub_(self.feature_mean).div_(self.feature_std)

    def reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor:
        """``normalise(reduce(features))`` -> reward ``(N, S)``: cellwise the MLP applied to each
        state's input, dense to the flattened whole."""
        if self.pool is None:
            return self.body(encoded).squeeze(-1)
        return self.body(encoded.flatten(1))

    def action_reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor | None:
        """``normalise(reduce(features))`` -> per-window move reward ``(N, A)``, None without a head.

        Read from the start state's input: the per-window channels (speed, its change, the
        speed history) are broadcast over the states, so the start row carries them all."""
        return None if self.action_head is None else self.action_head(encoded[:, self.start_row])


def build_reward_net(model_cfg: ModelConfig, n_channels: int, state_coords: np.ndarray,
                     n_actions: int | None = None) -> RewardNet:
    """The reward network for ``n_channels`` features over the states at ``state_coords`` (S, 2)
    of a lattice with ``n_actions`` moves (used by the move-reward head only).

    Parameters are initialised from torch's global generator: seed it first
    (``torch.manual_seed``) for a reproducible initialisation.
    """
    if n_channels < 1:
        raise ValueError(f"n_channels must be >= 1, got {n_channels}")
    return RewardNet(model_cfg, n_channels, np.asarray(state_coords), n_actions)
