"""The tabular Maximum Entropy core: soft value iteration and state visitation.

Everything here works on an explicit deterministic transition table
``next_state`` of shape ``(S, A)``: ``next_state[s, a]`` is the state reached by
taking action ``a`` in state ``s``, and ``-1`` marks an action that is not
available in ``s`` (lattice borders). All functions are batched over any
leading dimensions of the reward, differentiable, and computed in log space so
that rewards of large magnitude neither overflow nor underflow.

References: Ziebart et al., "Maximum Entropy Inverse Reinforcement Learning",
AAAI 2008 (Algorithm 1: backward pass for the policy, forward pass for the
expected state visitation frequencies); Wulfmeier, Ondruska & Posner,
"Maximum Entropy Deep Inverse Reinforcement Learning", arXiv:1507.04888
(Algorithms 1-3), whose gradient ``dL/dR = mu_D - E[mu]`` is what
:func:`state_visitation` provides the second term of.
"""

from __future__ import annotations

import torch

__all__ = [
    "validate_transitions",
    "soft_value_iteration",
    "state_distribution_per_step",
    "state_visitation",
    "sample_paths",
]


def validate_transitions(next_state: torch.Tensor) -> None:
    """Check that ``next_state`` is a usable ``(S, A)`` transition table.

    Raises ``ValueError`` when the table is not a 2-D integer tensor, when an
    entry lies outside ``[-1, S)``, or when some state has no available action
    (its soft value would be ``-inf`` and its policy undefined).
    """
    if next_state.dim() != 2:
        raise ValueError(f"next_state must have shape (S, A), got {tuple(next_state.shape)}")
    if next_state.dtype not in (torch.int64, torch.int32):
        raise ValueError(f"next_state must be an integer tensor, got {next_state.dtype}")
    n_states = next_state.shape[0]
    if bool(((next_state < -1) | (next_state >= n_states)).any()):
        raise ValueError(f"next_state entries must lie in [-1, {n_states}); -1 marks an unavailable action")
    dead_ends = (next_state < 0).all(dim=1).nonzero().flatten()
    if dead_ends.numel() > 0:
        raise ValueError(f"states without any available action: {dead_ends[:10].tolist()}")


def soft_value_iteration(
    reward: torch.Tensor, next_state: torch.Tensor, horizon: int, gamma: float
) -> torch.Tensor:
    """Finite-horizon soft (MaxEnt) value iteration; returns the time-indexed log-policy.

    Recursion (Ziebart 2008, Alg. 1, in log space; Wulfmeier 2015, Alg. 2)::

        V_H(s)    = R(s)
        Q_t(s, a) = R(s) + gamma * V_{t+1}(next_state[s, a])
        V_t(s)    = logsumexp_a Q_t(s, a)            (available actions only)
        log pi_t(a | s) = Q_t(s, a) - V_t(s)          t = 0 .. H-1

    With ``gamma = 1`` this is exactly the MaxEnt distribution over action
    sequences from a start state, ``P(a_0..a_{H-1}) ∝ exp(sum_{t=0..H} R(s_t))``.

    Args:
        reward: ``(..., S)`` reward per state.
        next_state: ``(S, A)`` long tensor, ``-1`` for unavailable actions.
        horizon: number of moves H >= 1.
        gamma: discount in (0, 1].

    Returns:
        ``(..., H, S, A)`` log-policy; ``-inf`` for unavailable actions.
    """
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon}")
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must lie in (0, 1], got {gamma}")
    if reward.shape[-1] != next_state.shape[0]:
        raise ValueError(
            f"reward has {reward.shape[-1]} states but next_state has {next_state.shape[0]}"
        )
    unavailable = next_state < 0
    # Unavailable entries gather state 0 and are then masked; gathering avoids a
    # Python loop over states and keeps the whole update one tensor expression.
    successor = next_state.clamp(min=0)
    value = reward
    log_policy_reversed = []
    for _ in range(horizon):
        # R(s) is common to every action of s, so it cancels in Q_t - V_t: the
        # policy is the softmax of the continuation values alone. Shifting by
        # the row maximum before exponentiating makes the shifted values exact
        # (nearby floats subtract exactly), so the policy stays normalised to
        # float precision even when values are of order 1e4 or more.
        continuation = (gamma * value[..., successor]).masked_fill(unavailable, float("-inf"))
        row_max = continuation.amax(dim=-1, keepdim=True).detach()
        shifted = continuation - row_max
        log_normaliser = shifted.exp().sum(dim=-1, keepdim=True).log()
        log_policy_reversed.append(shifted - log_normaliser)
        value = reward + (row_max + log_normaliser).squeeze(-1)
    log_policy_reversed.reverse()
    return torch.stack(log_policy_reversed, dim=-3)


def state_distribution_per_step(
    log_policy: torch.Tensor, next_state: torch.Tensor, start: torch.Tensor
) -> torch.Tensor:
    """Forward pass: the state distribution after each number of moves.

    ``D_0 = start`` and ``D_{t+1}(s') = sum_{s, a : next_state[s, a] = s'} D_t(s) pi_t(a | s)``
    (Ziebart 2008, Alg. 1, forward pass, kept per time step rather than summed).

    Args:
        log_policy: ``(..., H, S, A)`` from :func:`soft_value_iteration`.
        next_state: ``(S, A)`` transition table.
        start: ``(..., S)`` start-state distribution (broadcast against the batch).

    Returns:
        ``(..., H + 1, S)``; every row sums to the mass of ``start``.
    """
    n_states, n_actions = next_state.shape
    horizon = log_policy.shape[-3]
    policy = log_policy.exp()  # exp(-inf) = 0 removes unavailable actions
    batch_shape = torch.broadcast_shapes(policy.shape[:-3], start.shape[:-1])
    distribution = start.expand(*batch_shape, n_states)
    # Unavailable actions carry zero probability, so sending them to state 0
    # adds nothing there.
    target = next_state.clamp(min=0).reshape(-1)
    steps = [distribution]
    for t in range(horizon):
        flow = distribution.unsqueeze(-1) * policy[..., t, :, :]
        flow = flow.expand(*batch_shape, n_states, n_actions).reshape(*batch_shape, n_states * n_actions)
        distribution = torch.zeros_like(distribution).index_add(-1, target, flow)
        steps.append(distribution)
    return torch.stack(steps, dim=-2)


def state_visitation(
    log_policy: torch.Tensor, next_state: torch.Tensor, start: torch.Tensor
) -> torch.Tensor:
    """Expected state visitation counts ``E[mu](s) = sum_{t=0..H} D_t(s)``.

    The start state is included, so each result sums to ``H + 1`` for a
    normalised ``start``. With ``gamma = 1`` the gradient of the expert-path
    negative log-likelihood with respect to the reward is ``E[mu] - mu_D``
    (Wulfmeier 2015, Eq. 8, with the sign of a loss to minimise).

    Returns:
        ``(..., S)`` expected visits.
    """
    return state_distribution_per_step(log_policy, next_state, start).sum(dim=-2)


def sample_paths(
    log_policy: torch.Tensor,
    next_state: torch.Tensor,
    start_state: torch.Tensor,
    n_samples: int,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Sample state sequences ``s_0..s_H`` by rolling out the stochastic policy.

    Args:
        log_policy: ``(B, H, S, A)`` log-policy for a flat batch of B windows.
        next_state: ``(S, A)`` transition table.
        start_state: ``(B,)`` long start-state index per window.
        n_samples: rollouts per window.
        generator: torch generator for reproducible draws.

    Returns:
        ``(B, n_samples, H + 1)`` long state indices.
    """
    if log_policy.dim() != 4:
        raise ValueError(f"log_policy must have shape (B, H, S, A), got {tuple(log_policy.shape)}")
    batch, horizon, _, n_actions = log_policy.shape
    state = start_state.reshape(batch, 1).expand(batch, n_samples).clone()
    batch_index = torch.arange(batch, device=state.device).unsqueeze(-1).expand(batch, n_samples)
    path = [state]
    for t in range(horizon):
        probabilities = log_policy[batch_index, t, state].exp()  # (B, n_samples, A)
        action = torch.multinomial(
            probabilities.reshape(-1, n_actions), 1, generator=generator
        ).reshape(batch, n_samples)
        state = next_state[state, action]
        path.append(state)
    return torch.stack(path, dim=-1)
