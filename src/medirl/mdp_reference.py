"""Reference implementations of the MaxEnt recursions in :mod:`medirl.mdp` (tests and benchmark only).

Two references, each deliberately simple; do not use them for real work:

* the **oracle** (``*_loops``): a literal transcription of the equations, one state
  and one action at a time, in Python floats (double precision). The test suite
  compares the vectorised implementation against it, and ``python -m medirl.bench``
  times it as the "straightforward implementation" baseline (b);
* the **plain vectorised** reference (``plain_*``): the same recursions written the
  obvious way in torch (one gather plus ``torch.logsumexp`` per step, autograd for the
  gradient), which ``python -m medirl.bench`` times against :mod:`medirl.mdp` (c), and
  :func:`plain_sample_paths`, rollouts drawn with ``torch.multinomial`` (the sampler
  :func:`medirl.mdp.sample_paths` replaced; timed against it in (e)).

Conventions are those of :mod:`medirl.mdp` (``next_state[s][a] = -1`` marks an
unavailable action)::

    V_H(s)    = R(s)
    Q_t(s, a) = R(s) + r(a) + gamma * V_{t+1}(next_state[s][a])
    V_t(s)    = log sum_a exp Q_t(s, a)             (available actions only)
    log pi_t(a | s) = Q_t(s, a) - V_t(s)            t = 0 .. H-1
    D_0 = start,  D_{t+1}(s') = sum_{s, a : next_state[s][a] = s'} D_t(s) pi_t(a | s)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

__all__ = [
    "soft_value_iteration_loops",
    "state_distribution_per_step_loops",
    "state_visitation_loops",
    "plain_soft_value_iteration",
    "plain_state_visitation",
    "plain_sample_paths",
]


def _logsumexp(values: list[float]) -> float:
    """``log sum_i exp(v_i)`` shifted by the maximum so large magnitudes do not overflow."""
    top = max(values)
    return top + math.log(sum(math.exp(v - top) for v in values))


def soft_value_iteration_loops(
    reward: Sequence[float], next_state: Sequence[Sequence[int]], horizon: int, gamma: float,
    action_reward: Sequence[float] | None = None,
) -> list[list[list[float]]]:
    """Soft value iteration for one reward vector; returns ``log_policy[t][s][a]``.

    ``Q_t(s, a) = R(s) + r(a) + gamma * V_{t+1}(s')`` with ``r = action_reward`` (0 when None),
    ``V_H(s) = R(s)``.
    Unavailable actions get ``-inf``. Every state must have an available action.
    """
    n_actions = len(next_state[0]) if next_state else 0
    bonus = [0.0] * n_actions if action_reward is None else [float(r) for r in action_reward]
    n_states = len(reward)
    value = [float(r) for r in reward]  # V_H = R
    log_policy_reversed = []
    for _ in range(horizon):
        log_policy_t = []
        new_value = []
        for s in range(n_states):
            q = [
                reward[s] + bonus[a] + gamma * value[s_next] if s_next >= 0 else -math.inf
                for a, s_next in enumerate(next_state[s])
            ]
            v = _logsumexp([q_a for q_a in q if q_a != -math.inf])
            new_value.append(v)
            log_policy_t.append([q_a - v if q_a != -math.inf else -math.inf for q_a in q])
        log_policy_reversed.append(log_policy_t)
        value = new_value
    log_policy_reversed.reverse()
    return log_policy_reversed


def state_distribution_per_step_loops(
    log_policy: Sequence[Sequence[Sequence[float]]],
    next_state: Sequence[Sequence[int]],
    start: Sequence[float],
) -> list[list[float]]:
    """Forward pass for one start distribution; returns ``D[t][s]`` for t = 0..H."""
    n_states = len(start)
    distribution = [float(p) for p in start]
    steps = [distribution]
    for log_policy_t in log_policy:
        new_distribution = [0.0] * n_states
        for s in range(n_states):
            for a, s_next in enumerate(next_state[s]):
                if s_next >= 0:
                    new_distribution[s_next] += distribution[s] * math.exp(log_policy_t[s][a])
        distribution = new_distribution
        steps.append(distribution)
    return steps


def state_visitation_loops(
    log_policy: Sequence[Sequence[Sequence[float]]],
    next_state: Sequence[Sequence[int]],
    start: Sequence[float],
) -> list[float]:
    """Expected visits ``sum_{t=0..H} D_t(s)`` for one start distribution."""
    steps = state_distribution_per_step_loops(log_policy, next_state, start)
    return [sum(step[s] for step in steps) for s in range(len(start))]


def plain_soft_value_iteration(
    reward: torch.Tensor, next_state: torch.Tensor, horizon: int, gamma: float
) -> torch.Tensor:
    """The recursion of :func:`medirl.mdp.soft_value_iteration` written plainly.

    Unavailable actions gather a ``-inf`` appended to the values; ``torch.logsumexp``
    normalises; autograd differentiates.
    """
    n_states = next_state.shape[0]
    index = torch.where(next_state < 0, n_states, next_state)
    minus_inf = reward.new_full((*reward.shape[:-1], 1), -math.inf)
    value, steps = reward, []
    for _ in range(horizon):
        continuation = gamma * torch.cat([value, minus_inf], dim=-1)[..., index]
        log_normaliser = torch.logsumexp(continuation, dim=-1, keepdim=True)
        steps.append(continuation - log_normaliser)
        value = reward + log_normaliser.squeeze(-1)
    steps.reverse()
    return torch.stack(steps, dim=-3)


def plain_state_visitation(log_policy: torch.Tensor, next_state: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Expected visits via one gather over the predecessor table per step.

    ``prev[s', a]`` is the state that action ``a`` moves to ``s'`` (requires every
    action to map distinct states to distinct successors, as on a lattice).
    """
    n_states, n_actions = next_state.shape
    source, action = (next_state >= 0).nonzero(as_tuple=True)
    flat_prev = torch.full((n_states, n_actions), n_states * n_actions, dtype=torch.long)
    flat_prev[next_state[source, action], action] = source * n_actions + action
    policy = log_policy.exp()
    distribution = start.expand(*log_policy.shape[:-3], n_states)
    zero = policy.new_zeros((*log_policy.shape[:-3], 1))
    visits = distribution
    for t in range(log_policy.shape[-3]):
        flow = (distribution.unsqueeze(-1) * policy[..., t, :, :]).flatten(-2)
        distribution = torch.cat([flow, zero], dim=-1)[..., flat_prev].sum(dim=-1)
        visits = visits + distribution
    return visits


def plain_sample_paths(log_policy: torch.Tensor, next_state: torch.Tensor, start_state: torch.Tensor,
                       n_samples: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Rollouts ``(B, n_samples, H + 1)`` as :func:`medirl.mdp.sample_paths`, one ``torch.multinomial``
    draw per step over the gathered action probabilities (same distribution, other random numbers)."""
    batch, horizon, _, n_actions = log_policy.shape
    state = start_state.reshape(batch, 1).expand(batch, n_samples).clone()
    batch_index = torch.arange(batch).unsqueeze(-1).expand(batch, n_samples)
    path = [state]
    for t in range(horizon):
        probabilities = log_policy[batch_index, t, state].exp()  # (B, n_samples, A)
        action = torch.multinomial(probabilities.reshape(-1, n_actions), 1, generator=generator).reshape(batch, n_samples)
        state = next_state[state, action]
        path.append(state)
    return torch.stack(path, dim=-1)
