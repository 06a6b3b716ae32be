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

Constant-velocity prior (``ModelConfig.cv_prior`` = the initial ``w``)
    a learned scalar ``w`` times a fixed move feature, ``r_cv(a) = -w · |a - a_cv|``
    (``a_cv`` = the move repeating the last observed step, :attr:`medirl.lattice.Lattice.cv_move_distance`),
    added to the move reward ``r(a)`` of :func:`medirl.mdp.soft_value_iteration`. At large ``w``
    every step repeats the observed one, i.e. the MaxEnt path distribution concentrates on
    constant velocity; the state reward and the move-reward head must pay to move it away.
    For the MaxEnt loss at gamma = 1, ``dL/dw = sum_t |a_t - a_cv|`` over the demonstrated moves
    minus its expectation under the policy, ``E_pi[sum_t |a_t - a_cv|]``.

Seed ensembles (``ModelConfig.ensemble_size`` = K > 1, :class:`RewardEnsemble`)
    K networks of the same architecture, initialised from K seeds and trained
    independently on the same windows (:func:`medirl.train.train_variant`), whose state and
    move rewards are averaged: ``R(s) = (1/K) sum_k R_k(s)``, ``r(a) = (1/K) sum_k r_k(a)``.
    Under the MaxEnt path distribution ``P(path) ∝ exp(sum_t R(s_t) + sum_t r(a_t))`` this is
    the normalised geometric mean (product of experts) of the members' path
    distributions: a path keeps its probability only where every member gives it some,
    and what one seed's initialisation invents alone is damped by the others.

Goal reward (``ModelConfig.goal_reward``)
    a second head giving a reward ``G(s)`` earned only by the state the path ends in after
    the 12 moves (:func:`medirl.mdp.soft_value_iteration`'s ``terminal_reward``), from the same
    normalised input as ``R``: where a pedestrian ends up, apart from what it passes on the
    way (Ziebart et al. 2009's destinations; P2T's goals, Deo & Trivedi 2020). At gamma = 1
    ``dL/dG(s) = P(s_H = s) - [s = demonstrated s_H]``.

Both normalise the input with per-channel mean and standard deviation of the training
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

__all__ = ["RewardNet", "RewardEnsemble", "RewardModel", "build_reward_net", "pooling_matrix"]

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


def _mlp(n_in: int, hidden: tuple[int, ...], n_out: int, activation: type[nn.Module],
         dropout: float = 0.0) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(n_in, width), activation()]
        if dropout > 0:  # no layer at 0, so the paper's network keeps its state-dict keys
            layers.append(nn.Dropout(dropout))
        n_in = width
    layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


ACTION_HEAD_WIDTH = 32
"""Hidden width of the move-reward head (``ModelConfig.action_reward``)."""


class _RewardModel(nn.Module):
    """What forecasting and training read from a reward model: the rewards of raw features,
    via ``reduce``, ``normalise``, ``reward_from_encoded`` and ``action_reward_from_encoded``."""

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Features ``(N, S, C)`` -> state reward ``(N, S)``."""
        return self.reward_from_encoded(self.normalise(self.reduce(features)))

    def rewards(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
        """Features ``(N, S, C)`` -> state reward ``(N, S)``, move reward ``(N, A)`` and terminal
        reward ``(N, S)`` (None without their heads), the arguments of :func:`medirl.mdp.soft_value_iteration`."""
        encoded = self.normalise(self.reduce(features))
        return (self.reward_from_encoded(encoded), self.action_reward_from_encoded(encoded),
                self.terminal_reward_from_encoded(encoded))


class RewardNet(_RewardModel):
    """Per-window reward over the lattice states from per-state features (module docstring)."""

    def __init__(self, cfg: ModelConfig, n_channels: int, state_coords: np.ndarray, n_actions: int | None,
                 cv_move_distance: np.ndarray | None = None) -> None:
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
            self.body = _mlp(self.pool.shape[0] * n_channels, cfg.hidden_sizes, self.n_states, activation, cfg.dropout)
            # The block that holds the start cell: the head reads the start's (pooled) input.
            self.start_row = int(self.pool[:, int(start[0])].argmax())
        else:
            self.register_buffer("pool", None)
            self.body = _mlp(n_channels, cfg.hidden_sizes, 1, activation, cfg.dropout)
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
        self.cv_prior_weight: nn.Parameter | None = None
        if cfg.cv_prior != 0:
            if cv_move_distance is None or n_actions is None or len(cv_move_distance) != n_actions:
                raise ValueError("cv_prior needs the distance of each of the lattice's n_actions moves from the "
                                 "constant-velocity move (Lattice.cv_move_distance)")
            # A parameter and a buffer of their own, after the rest: no other weight's initialisation changes.
            self.register_buffer("cv_move_distance", torch.as_tensor(cv_move_distance, dtype=torch.float32))
            self.cv_prior_weight = nn.Parameter(torch.tensor(float(cfg.cv_prior)))
        self.goal_head: nn.Sequential | None = None
        if cfg.goal_reward:
            # Built last, so no other weight's initialisation depends on this option; the zero last
            # layer starts training from no goal (the path rewards alone).
            if self.pool is None:
                self.goal_head = _mlp(n_channels, (ACTION_HEAD_WIDTH,), 1, activation)
            else:
                self.goal_head = _mlp(self.pool.shape[0] * n_channels, (ACTION_HEAD_WIDTH,), self.n_states, activation)
            nn.init.zeros_(self.goal_head[-1].weight)
            nn.init.zeros_(self.goal_head[-1].bias)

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

    def _per_state(self, mlp: nn.Sequential, encoded: torch.Tensor) -> torch.Tensor:
        """``(N, S)`` from ``mlp``: cellwise applied to each state's input, dense to the flattened whole."""
        if self.pool is None:
            return mlp(encoded).squeeze(-1)
        return mlp(encoded.flatten(1))

    def reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor:
        """``normalise(reduce(features))`` -> reward ``(N, S)``."""
        return self._per_state(self.body, encoded)

    def action_reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor | None:
        """``normalise(reduce(features))`` -> per-window move reward ``(N, A)``, None without a head.

        Read from the start state's input: the per-window channels (speed, its change, the
        speed history) are broadcast over the states, so the start row carries them all.
        With ``cv_prior`` the fixed prior ``-w · |a - a_cv|`` (module docstring) is added."""
        head = None if self.action_head is None else self.action_head(encoded[:, self.start_row])
        if self.cv_prior_weight is None:
            return head
        prior = (-self.cv_prior_weight * self.cv_move_distance).expand(len(encoded), -1)
        return prior if head is None else head + prior

    def terminal_reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor | None:
        """``normalise(reduce(features))`` -> goal reward ``G(s)`` of the final state ``(N, S)``, None without a head
        (``ModelConfig.goal_reward``; cellwise: the same small MLP per state, dense: one over the whole input)."""
        return None if self.goal_head is None else self._per_state(self.goal_head, encoded)


class RewardEnsemble(_RewardModel):
    """K :class:`RewardNet` members of one architecture whose rewards are averaged (module docstring).

    The members read the same normalised input: they share the lattice (so ``reduce`` is the
    same) and are trained on the same windows, whose channel statistics
    :meth:`set_normalisation` gives to every member. Their state-dict keys are
    ``members.<k>.…``; a single network (K = 1) is a plain :class:`RewardNet`, so models
    without an ensemble keep their keys.
    """

    def __init__(self, members: list[RewardNet]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        self.members = nn.ModuleList(members)

    @property
    def feature_mean(self) -> torch.Tensor:
        """The members' (common) channel means: where the inputs live."""
        return self.members[0].feature_mean

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """The same training-set channel statistics for every member (:meth:`RewardNet.set_normalisation`)."""
        for member in self.members:
            member.set_normalisation(mean, std)

    def reduce(self, features: torch.Tensor) -> torch.Tensor:
        """The members' common :meth:`RewardNet.reduce`."""
        return self.members[0].reduce(features)

    def normalise(self, reduced: torch.Tensor) -> torch.Tensor:
        """The members' common :meth:`RewardNet.normalise`."""
        return self.members[0].normalise(reduced)

    def reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor:
        """The mean of the members' state rewards ``(N, S)``."""
        return self._mean([member.reward_from_encoded(encoded) for member in self.members])

    def action_reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor | None:
        """The mean of the members' move rewards ``(N, A)``, None when they have none."""
        return self._mean([member.action_reward_from_encoded(encoded) for member in self.members])

    def terminal_reward_from_encoded(self, encoded: torch.Tensor) -> torch.Tensor | None:
        """The mean of the members' goal rewards ``(N, S)``, None when they have none."""
        return self._mean([member.terminal_reward_from_encoded(encoded) for member in self.members])

    @staticmethod
    def _mean(parts: list[torch.Tensor | None]) -> torch.Tensor | None:
        return None if parts[0] is None else torch.stack(parts).mean(dim=0)


RewardModel = RewardNet | RewardEnsemble
"""What a run trains and forecasts with: one network or an ensemble (``ModelConfig.ensemble_size``)."""


def build_reward_net(model_cfg: ModelConfig, n_channels: int, state_coords: np.ndarray,
                     n_actions: int | None = None, cv_move_distance: np.ndarray | None = None) -> RewardNet:
    """The reward network for ``n_channels`` features over the states at ``state_coords`` (S, 2)
    of a lattice with ``n_actions`` moves (used by the move-reward head only) whose distances
    from the constant-velocity move are ``cv_move_distance`` (A,) (used by ``cv_prior`` only).

    One network, whatever ``model_cfg.ensemble_size`` (:func:`medirl.train.build_model` builds the
    members of an ensemble, each from its own seed). Parameters are initialised from torch's
    global generator: seed it first (``torch.manual_seed``) for a reproducible initialisation.
    """
    if n_channels < 1:
        raise ValueError(f"n_channels must be >= 1, got {n_channels}")
    return RewardNet(model_cfg, n_channels, np.asarray(state_coords), n_actions, cv_move_distance)
