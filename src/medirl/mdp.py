"""The tabular Maximum Entropy core: soft value iteration and state visitation.

Everything here works on an explicit deterministic transition table
``next_state`` of shape ``(S, A)`` (:mod:`medirl.transitions`): ``next_state[s, a]``
is the state reached by taking action ``a`` in state ``s``, and ``-1`` marks an
action that is not available in ``s`` (lattice borders). All functions are batched over any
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

import math
from typing import TYPE_CHECKING

import numpy as np
import torch

from medirl.transitions import Transitions, transitions_for

if TYPE_CHECKING:
    from medirl.reachable import StartPolicy

__all__ = [
    "soft_value_iteration",
    "state_distribution_per_step",
    "state_visitation",
    "rollout_thresholds",
    "policy_rows",
    "sample_paths",
]


def _check_device(tensor: torch.Tensor, name: str, next_state: torch.Tensor) -> None:
    """Index tables live on ``next_state``'s device; a mismatch would fail deep inside a gather."""
    if tensor.device != next_state.device:
        raise ValueError(f"{name} is on {tensor.device} but next_state is on {next_state.device}")


def _clamped_exp(log_values: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    """``exp(max(log_values, log(tiny) + 1))`` into ``out``: exp without subnormal results.

    Arguments below ``log(smallest normal float)`` (the ``-inf`` of unavailable
    actions, and the very negative log-probabilities of peaked policies) make
    ``exp`` produce subnormals, which x86 CPUs handle through slow microcode
    assists: measured 3x slower with 4 % ``-inf`` entries and up to 20x slower
    when most entries underflow. Clamping first changes only probabilities
    below ``3e-38`` (float32; ``1e-307`` float64) into that value, which cannot
    move a sum that contains the row's largest term (1 after the shift) or any
    normal flow; unavailable entries are never read by :meth:`medirl.transitions.Transitions.push`
    or weighted by :meth:`~medirl.transitions.Transitions.pull` (fill 0), so their exact zeros in
    the results stay exact.
    """
    floor = math.log(torch.finfo(log_values.dtype).tiny) + 1.0
    return torch.clamp(log_values, min=floor, out=out).exp_()


_SAME_WIDTH_INTEGER = {torch.float16: torch.int16, torch.bfloat16: torch.int16,
                       torch.float32: torch.int32, torch.float64: torch.int64}
"""The integer type whose values :func:`sample_paths` reads a float type's bit patterns as."""


def _search_width(n_actions: int) -> int:
    """Entries of a row of :func:`sample_paths`' search table: the least power of two ``W >= A``,
    so that the halvings ``W/2, .., 1`` reach every count ``0 .. A - 1`` of entries below ``u``."""
    return 1 << (n_actions - 1).bit_length()


def _threshold_bits(thresholds: torch.Tensor | None, horizon: int, n_rollouts: int,
                    generator: torch.Generator | None, log_policy: torch.Tensor) -> torch.Tensor:
    """The uniforms of :func:`sample_paths` ``(horizon, n_rollouts)``, given (``thresholds``) or drawn
    from ``generator`` (:func:`rollout_thresholds`) in ``log_policy``'s dtype and device, as the bit
    patterns of integers of the same width, which :func:`_search_rows` compares with the table's.
    Given ones are checked: a negative or NaN uniform would move the search out of its row."""
    if thresholds is None:
        threshold = rollout_thresholds(horizon, n_rollouts, generator, log_policy.device, log_policy.dtype)
        return threshold.view(_SAME_WIDTH_INTEGER[threshold.dtype])
    if tuple(thresholds.shape) != (horizon, n_rollouts):
        raise ValueError(f"sample_paths: thresholds of shape {tuple(thresholds.shape)}, need {(horizon, n_rollouts)}")
    threshold = thresholds.to(device=log_policy.device, dtype=log_policy.dtype)
    threshold_bits = threshold.view(_SAME_WIDTH_INTEGER[threshold.dtype])
    lowest, highest = threshold_bits.aminmax()
    infinity_bits = torch.tensor(float("inf"), dtype=threshold.dtype).view(threshold_bits.dtype)
    if int(lowest) < 0 or int(highest) > int(infinity_bits):
        raise ValueError("sample_paths: thresholds must be non-negative numbers (uniforms in (0, 1])")
    return threshold_bits


def _search_rows(table_bits: torch.Tensor, threshold_bits: torch.Tensor, width: int,
                 position: torch.Tensor, probe: torch.Tensor) -> None:
    """Branch-free binary search of every rollout's row (:func:`sample_paths`): ``position`` holds
    each rollout's row start in the flat table of rows of ``width`` entries and ends at the start
    plus the count of the row's entries below the rollout's uniform; ``probe`` is a work buffer.

    With ``h = W/2, .., 1``, ``p += h`` where ``F(p + h - 1) < u``. The comparison runs on the
    floats' bit patterns, whose order is the floats' for non-negative non-NaN values: the sign of
    ``F_bits - u_bits``, shifted down to -1 or 0, moves the search without a bool-to-integer
    conversion."""
    sign_shift = torch.iinfo(probe.dtype).bits - 1
    half = width // 2
    while half:
        torch.index_select(table_bits[half - 1:], 0, position, out=probe)
        probe.sub_(threshold_bits).bitwise_right_shift_(sign_shift)  # -1 where F < u, else 0
        position.sub_(probe, alpha=half)
        half //= 2


_CHUNK_ELEMENTS = 1 << 17
"""Batch rows processed together: work buffers of ~128 K entries (512 KB float32) stay
in a core's L2 cache across a step's passes; whole-batch buffers (9 MB at S = 1024,
A = 9, B = 256) ran 30 % slower."""


def _row_chunks(n_rows: int, transitions: Transitions) -> tuple[list[slice], int]:
    """Slices of at most ``_CHUNK_ELEMENTS / (A * S)`` rows (at least one) covering ``n_rows``."""
    size = max(1, _CHUNK_ELEMENTS // (transitions.n_actions * transitions.n_states))
    size = min(size, max(n_rows, 1))
    return [slice(lo, min(lo + size, n_rows)) for lo in range(0, n_rows, size)], size


def _soft_maximum(continuation: torch.Tensor, action_reward: torch.Tensor | None, exponential: torch.Tensor,
                  row_max: torch.Tensor, log_normaliser: torch.Tensor) -> None:
    """One step of the soft value recursion on pulled ``(n, A, S)`` successor values, in place:
    ``c = gamma V_{t+1}(next_state) + r(a)``, ``row_max = max_a c``, ``continuation = c - row_max``
    and ``log_normaliser = log sum_a exp(c - row_max)`` (``(n, 1, S)`` each); ``exponential`` is a
    work buffer of ``continuation``'s shape.

    R(s) is common to every action of s, so it cancels in Q_t - V_t: the policy is the softmax
    of the continuation values alone. Shifting by the row maximum before exponentiating makes
    the shifted values exact (nearby floats subtract exactly), so the policy stays normalised
    to float precision even when values are of order 1e4 or more."""
    if action_reward is not None:  # -inf + r stays -inf where unavailable
        continuation.add_(action_reward)
    torch.amax(continuation, dim=-2, keepdim=True, out=row_max)
    continuation.sub_(row_max)
    _clamped_exp(continuation, out=exponential)
    torch.sum(exponential, dim=-2, keepdim=True, out=log_normaliser).log_()


def _soft_maximum_adjoint(grad_continuation: torch.Tensor, log_policy: torch.Tensor, grad_value: torch.Tensor,
                          policy: torch.Tensor) -> None:
    """The adjoint of one :func:`_soft_maximum` step, in place: ``grad_continuation`` ``(n, A, S)`` holds the
    incoming gradient ``G_t`` of ``log pi_t`` and becomes ``dL/dc_t = G_t + pi_t (dL/dV_t - sum_a G_t)``, with
    ``log_policy`` the step's ``(n, A, S)`` log-policy, ``grad_value`` ``dL/dV_t`` ``(n, S)`` and ``policy`` a work
    buffer of ``grad_continuation``'s shape."""
    _clamped_exp(log_policy, out=policy)
    coefficient = grad_continuation.sum(dim=-2, keepdim=True).sub_(grad_value.unsqueeze(-2))
    grad_continuation.sub_(policy.mul_(coefficient))


class _SoftValueIteration(torch.autograd.Function):
    """Soft value iteration on ``(N, S)`` rewards with a hand-written backward pass.

    Autograd through the recursion would keep half a dozen ``(N, H, S, A)``
    intermediates alive; the analytic backward needs only the log-policy it
    returns. With ``c_t(s, a) = gamma * V_{t+1}(next_state[s, a])``,
    ``log pi_t = c_t - logsumexp_a c_t`` and ``V_t = R + logsumexp_a c_t``, the
    adjoints, swept from t = 0 (where ``dL/dV_0 = 0``) to t = H, are::

        dL/dc_t(s, a)    = G_t(s, a) + pi_t(a | s) * (dL/dV_t(s) - sum_a' G_t(s, a'))
        dL/dV_{t+1}(s')  = gamma * sum_{s, a : next_state[s, a] = s'} dL/dc_t(s, a)
        dL/dR(s)         = sum_{t=0..H} dL/dV_t(s)

    where ``G_t`` is the incoming gradient of ``log pi_t``. Gradients arriving at
    unavailable entries are dropped, as a mask would drop them. Rows are
    independent, so both passes run over :func:`_row_chunks`.
    """

    @staticmethod
    def forward(ctx, reward, action_reward, transitions, horizon, gamma):
        n_rows, n_states = reward.shape
        n_actions = transitions.n_actions
        # Action-major storage; the caller gets the (N, H, S, A) view of it.
        storage = reward.new_empty(n_rows, horizon, n_actions, n_states)
        chunks, size = _row_chunks(n_rows, transitions)
        # gamma * V_{t+1} is written straight into the buffer that the next step pulls from.
        value_buffer = transitions.value_buffer(size, float("-inf"), reward)
        continuation_buffer = reward.new_empty(size, n_actions, n_states)
        exponential_buffer = torch.empty_like(continuation_buffer)
        row_max_buffer = reward.new_empty(size, 1, n_states)
        log_normaliser_buffer = torch.empty_like(row_max_buffer)
        for rows in chunks:
            chunk_reward = reward[rows]
            n = chunk_reward.shape[0]
            padded_value, continuation, exponential = value_buffer[:n], continuation_buffer[:n], exponential_buffer[:n]
            row_max, log_normaliser = row_max_buffer[:n], log_normaliser_buffer[:n]
            chunk_action_reward = None if action_reward is None else action_reward[rows].unsqueeze(-1)
            value = padded_value[:, :-1]
            value.copy_(chunk_reward)  # V_H
            for t in reversed(range(horizon)):
                if gamma != 1.0:
                    value.mul_(gamma)
                transitions.pull_padded(padded_value, out=continuation)
                _soft_maximum(continuation, chunk_action_reward, exponential, row_max, log_normaliser)
                torch.sub(continuation, log_normaliser, out=storage[rows, t])
                torch.add(chunk_reward, row_max.add_(log_normaliser).squeeze(-2), out=value)  # V_t
        log_policy = storage.transpose(-1, -2)
        ctx.save_for_backward(log_policy)
        ctx.transitions, ctx.gamma = transitions, gamma
        ctx.has_action_reward = action_reward is not None
        return log_policy

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_log_policy):
        (log_policy,) = ctx.saved_tensors
        transitions, gamma = ctx.transitions, ctx.gamma
        n_rows, horizon, n_states, n_actions = log_policy.shape
        # (N, H, A, S) views: contiguous for tensors in this module's layout.
        log_policy, grad_log_policy = log_policy.transpose(-1, -2), grad_log_policy.transpose(-1, -2)
        grad_reward = log_policy.new_zeros(n_rows, n_states)
        grad_action = log_policy.new_zeros(n_rows, n_actions) if ctx.has_action_reward else None
        chunks, size = _row_chunks(n_rows, transitions)
        push_buffer = transitions.push_buffer(size, log_policy)
        policy_buffer = log_policy.new_empty(size, n_actions, n_states)
        scratch_buffer = torch.empty_like(policy_buffer)
        for rows in chunks:
            n = rows.stop - rows.start
            buffer, policy, scratch = push_buffer[:n], policy_buffer[:n], scratch_buffer[:n]
            grad_continuation = transitions.flow_view(buffer)
            grad_value = log_policy.new_zeros(n, n_states)  # dL/dV_0 = 0
            for t in range(horizon):
                grad_reward[rows] += grad_value
                grad_continuation.copy_(grad_log_policy[rows, t])
                _soft_maximum_adjoint(grad_continuation, log_policy[rows, t], grad_value, policy)
                if grad_action is not None:  # c_t(s, a) = r(a) + gamma V_{t+1}(s'): dL/dr(a) = sum_{t,s} dL/dc_t
                    grad_action[rows] += grad_continuation.sum(dim=-1)
                grad_value = transitions.push(buffer, scratch)
                if gamma != 1.0:
                    grad_value.mul_(gamma)
            grad_reward[rows] += grad_value  # V_H = R
        return grad_reward, grad_action, None, None, None


class _StateDistributionPerStep(torch.autograd.Function):
    """Forward pass on ``(N, H, S, A)`` log-policies and ``(N, S)`` starts, hand-written backward.

    With ``D_{t+1}(s') = sum_{s, a -> s'} D_t(s) pi_t(a | s)`` and incoming
    gradients ``g_t = dL/dD_t`` (direct part), swept from t = H down to 0::

        dL/dlog pi_t(a | s) = pi_t(a | s) * D_t(s) * dL/dD_{t+1}(next_state[s, a])
        dL/dD_t(s)          = g_t(s) + sum_a pi_t(a | s) * dL/dD_{t+1}(next_state[s, a])

    Only the ``(N, H + 1, S)`` result is kept for the backward pass; the policy
    is recomputed from the log-policy one step at a time. Rows run over
    :func:`_row_chunks`.
    """

    @staticmethod
    def forward(ctx, log_policy, start, transitions):
        n_rows, horizon, n_states, n_actions = log_policy.shape
        steps = log_policy.new_empty(n_rows, horizon + 1, n_states)
        steps[:, 0] = start
        action_major = log_policy.transpose(-1, -2)  # contiguous when made by soft_value_iteration
        chunks, size = _row_chunks(n_rows, transitions)
        push_buffer = transitions.push_buffer(size, log_policy)
        scratch_buffer = log_policy.new_empty(size, n_actions, n_states)
        for rows in chunks:
            n = rows.stop - rows.start
            buffer, scratch = push_buffer[:n], scratch_buffer[:n]
            flow = transitions.flow_view(buffer)
            distribution = start[rows]
            for t in range(horizon):
                # Unavailable actions carry no flow: push() never reads them.
                _clamped_exp(action_major[rows, t], out=flow)
                flow.mul_(distribution.unsqueeze(-2))
                distribution = transitions.push(buffer, scratch)
                steps[rows, t + 1] = distribution
        ctx.save_for_backward(log_policy, steps)
        ctx.transitions = transitions
        return steps

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_steps):
        log_policy, steps = ctx.saved_tensors
        transitions = ctx.transitions
        n_rows, horizon, n_states, n_actions = log_policy.shape
        need_log_policy = ctx.needs_input_grad[0]
        action_major = log_policy.transpose(-1, -2)
        # The gradient is returned in the same action-major layout as the log-policy.
        grad_storage = torch.empty_like(action_major, memory_format=torch.contiguous_format) if need_log_policy else None
        grad_start = log_policy.new_empty(n_rows, n_states)
        chunks, size = _row_chunks(n_rows, transitions)
        policy_buffer = log_policy.new_empty(size, n_actions, n_states)
        successor_buffer = torch.empty_like(policy_buffer)
        for rows in chunks:
            n = rows.stop - rows.start
            policy, successor_gradient = policy_buffer[:n], successor_buffer[:n]
            grad_distribution = grad_steps[rows, horizon]
            for t in reversed(range(horizon)):
                _clamped_exp(action_major[rows, t], out=policy)
                # pi_t(a | s) * dL/dD_{t+1}(next_state[s, a])
                weighted = transitions.pull(grad_distribution, 0.0, out=successor_gradient).mul_(policy)
                if need_log_policy:
                    torch.mul(weighted, steps[rows, t].unsqueeze(-2), out=grad_storage[rows, t])
                grad_distribution = grad_steps[rows, t] + weighted.sum(dim=-2)
            grad_start[rows] = grad_distribution
        grad_log_policy = grad_storage.transpose(-1, -2) if need_log_policy else None
        return grad_log_policy, grad_start, None


def _value_iteration_inputs(reward: torch.Tensor, next_state: torch.Tensor, horizon: int, gamma: float,
                            action_reward: torch.Tensor | None
                            ) -> tuple[Transitions, torch.Size, torch.Tensor, torch.Tensor | None]:
    """The checked arguments of :func:`soft_value_iteration` (and :func:`medirl.reachable.start_policy`):
    the transitions, the reward's batch shape, the ``(N, S)`` rewards and the ``(N, A)`` action rewards."""
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon}")
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must lie in (0, 1], got {gamma}")
    transitions = transitions_for(next_state)
    if reward.dim() < 1 or reward.shape[-1] != transitions.n_states:
        raise ValueError(
            f"reward has {reward.shape[-1] if reward.dim() else 0} states "
            f"but next_state has {transitions.n_states}"
        )
    _check_device(reward, "reward", next_state)
    batch_shape = reward.shape[:-1]
    flat = reward.reshape(-1, transitions.n_states)
    flat_action = None
    if action_reward is not None:
        if tuple(action_reward.shape) != (*batch_shape, transitions.n_actions):
            raise ValueError(f"action_reward must have shape {(*batch_shape, transitions.n_actions)}, "
                             f"got {tuple(action_reward.shape)}")
        _check_device(action_reward, "action_reward", next_state)
        flat_action = action_reward.reshape(-1, transitions.n_actions).to(reward.dtype)
    return transitions, batch_shape, flat, flat_action


def soft_value_iteration(
    reward: torch.Tensor, next_state: torch.Tensor, horizon: int, gamma: float,
    action_reward: torch.Tensor | None = None,
) -> torch.Tensor:
    """Finite-horizon soft (MaxEnt) value iteration; returns the time-indexed log-policy.

    Recursion (Ziebart 2008, Alg. 1, in log space; Wulfmeier 2015, Alg. 2)::

        V_H(s)    = R(s)
        Q_t(s, a) = R(s) + r(a) + gamma * V_{t+1}(next_state[s, a])
        V_t(s)    = logsumexp_a Q_t(s, a)            (available actions only)
        log pi_t(a | s) = Q_t(s, a) - V_t(s)          t = 0 .. H-1

    ``r(a)`` is an optional per-row action reward (0 when ``action_reward`` is None): a
    preference for a move, whatever the state, e.g. for a step length on a lattice with
    several (:mod:`medirl.lattice`). With ``gamma = 1`` this is exactly the MaxEnt distribution
    over action sequences from a start state,
    ``P(a_0..a_{H-1}) ∝ exp(sum_{t=0..H} R(s_t) + sum_{t=0..H-1} r(a_t))`` (Ziebart 2008's
    reward on state-action features). Differentiable with respect to ``reward`` and
    ``action_reward`` (first-order gradients only).

    Args:
        reward: ``(..., S)`` reward per state.
        next_state: ``(S, A)`` long tensor, ``-1`` for unavailable actions.
        horizon: number of moves H >= 1.
        gamma: discount in (0, 1].
        action_reward: optional ``(..., A)`` reward per action, same leading shape as ``reward``.

    Returns:
        ``(..., H, S, A)`` log-policy; ``-inf`` for unavailable actions. It is a
        transposed view of action-major storage (not contiguous: use
        ``reshape``, not ``view``, to flatten its last two axes).
    """
    transitions, batch_shape, flat, flat_action = _value_iteration_inputs(reward, next_state, horizon, gamma,
                                                                          action_reward)
    log_policy = _SoftValueIteration.apply(flat, flat_action, transitions, int(horizon), float(gamma))
    return log_policy.view(*batch_shape, horizon, transitions.n_states, transitions.n_actions)


def state_distribution_per_step(
    log_policy: torch.Tensor, next_state: torch.Tensor, start: torch.Tensor
) -> torch.Tensor:
    """Forward pass: the state distribution after each number of moves.

    ``D_0 = start`` and ``D_{t+1}(s') = sum_{s, a : next_state[s, a] = s'} D_t(s) pi_t(a | s)``
    (Ziebart 2008, Alg. 1, forward pass, kept per time step rather than summed).
    Differentiable with respect to ``log_policy`` and ``start`` (first order).

    Args:
        log_policy: ``(..., H, S, A)`` from :func:`soft_value_iteration`.
        next_state: ``(S, A)`` transition table.
        start: ``(..., S)`` start-state distribution (broadcast against the batch).

    Returns:
        ``(..., H + 1, S)``; every row sums to the mass of ``start``.
    """
    transitions = transitions_for(next_state)
    n_states, n_actions = transitions.n_states, transitions.n_actions
    if log_policy.dim() < 3 or tuple(log_policy.shape[-2:]) != (n_states, n_actions):
        raise ValueError(
            f"log_policy must have shape (..., H, {n_states}, {n_actions}) to match next_state, "
            f"got {tuple(log_policy.shape)}"
        )
    if start.dim() < 1 or start.shape[-1] != n_states:
        raise ValueError(f"start must have shape (..., {n_states}), got {tuple(start.shape)}")
    _check_device(log_policy, "log_policy", next_state)
    _check_device(start, "start", next_state)
    horizon = log_policy.shape[-3]
    # numpy's rule is the same; torch.broadcast_shapes imports sympy on first use (0.4 s a job).
    batch_shape = torch.Size(np.broadcast_shapes(tuple(log_policy.shape[:-3]), tuple(start.shape[:-1])))
    dtype = torch.promote_types(log_policy.dtype, start.dtype)
    # expand + reshape is a view whenever the policy already has the full batch
    # shape (the usual case); it copies only when ``start`` adds batch axes.
    flat_policy = log_policy.to(dtype).expand(*batch_shape, horizon, n_states, n_actions)
    flat_start = start.to(dtype).expand(*batch_shape, n_states).reshape(-1, n_states)
    steps = _StateDistributionPerStep.apply(
        flat_policy.reshape(-1, horizon, n_states, n_actions), flat_start, transitions
    )
    return steps.view(*batch_shape, horizon + 1, n_states)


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


def rollout_thresholds(horizon: int, n_rollouts: int, generator: torch.Generator | None = None,
                       device: torch.device | str = "cpu", dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """The uniforms ``u ~ U(0, 1]`` of :func:`sample_paths`, ``(horizon, n_rollouts)``: one numpy PCG64
    stream seeded by a draw of ``generator`` (numpy's float32 uniforms cost a third of ``torch.rand``'s)."""
    stream_seed = int(torch.randint(0, 2 ** 62, (), generator=generator,
                                    device=generator.device if generator is not None else "cpu"))
    uniform = np.random.default_rng(stream_seed).random((horizon, n_rollouts), dtype=np.float32)
    return torch.from_numpy(np.subtract(1.0, uniform, out=uniform)).to(device=device, dtype=dtype)


def policy_rows(log_policy: "torch.Tensor | StartPolicy", window: torch.Tensor, step: torch.Tensor | int,
                state: torch.Tensor) -> torch.Tensor:
    """``log pi_step(. | state)`` of batch row ``window``, ``(..., A)`` over the broadcast shape of the
    index tensors: ``log_policy[window, step, state]`` of a ``(B, H, S, A)`` table, or the same rows of
    a :class:`medirl.reachable.StartPolicy`."""
    if isinstance(log_policy, torch.Tensor):
        return log_policy[window, step, state]
    return log_policy.rows(window, step, state)


def sample_paths(
    log_policy: "torch.Tensor | StartPolicy",
    next_state: torch.Tensor,
    start_state: torch.Tensor,
    n_samples: int,
    generator: torch.Generator | None = None,
    thresholds: torch.Tensor | None = None,
) -> torch.Tensor:
    """Sample state sequences ``s_0..s_H`` by rolling out the stochastic policy.

    Inverse-CDF draw: with the normalised cumulative policy ``F_t(a | s) = sum_{b <= a}
    pi_t(b | s) / sum_b pi_t(b | s)`` and one uniform ``u ~ U(0, 1]`` per move, the action
    is the first ``a`` with ``F_t(a | s) >= u``, i.e. the number of ``a < A - 1`` with
    ``F_t(a | s) < u`` (``F_t(A-1 | s) = 1`` exactly, so it is never passed; an action of
    probability zero has ``F_t(a) = F_t(a - 1)`` and is never the first; ``u = 0`` is
    excluded because it would pick action 0 whatever its probability). Each step builds
    ``F_t`` only for the (window, state) rows some rollout is in (a few hundred of a
    window's states by step 12), in rows of :func:`_search_width` entries padded with
    ``+inf``, and finds every rollout's action by the same branch-free binary search of its
    row: with ``p = 0`` and ``h = W/2, W/4, .., 1``, ``p += h`` where ``F_t(p + h - 1 | s) < u``
    (the count of entries below ``u``, as ``F_t`` is non-decreasing along a row), one gather
    and comparison of all rollouts per halving. The uniforms are :func:`rollout_thresholds`
    drawn from ``generator``, so the rollouts are a deterministic function of the generator's
    state; or they are given (``thresholds``), so that the windows of one draw can be rolled
    out in parts.

    Args:
        log_policy: ``(B, H, S, A)`` log-policy for a flat batch of B windows, or the
            :class:`medirl.reachable.StartPolicy` of B windows whose rollouts start at its start.
        next_state: ``(S, A)`` transition table.
        start_state: ``(B,)`` long start-state index per window.
        n_samples: rollouts per window.
        generator: torch generator for reproducible draws.
        thresholds: ``(H, B * n_samples)`` the uniforms of the rollouts, window-major (instead of
            drawing them from ``generator``).

    Returns:
        ``(B, n_samples, H + 1)`` long state indices.
    """
    if isinstance(log_policy, torch.Tensor) and log_policy.dim() != 4:
        raise ValueError(f"log_policy must have shape (B, H, S, A), got {tuple(log_policy.shape)}")
    batch, horizon, n_states, n_actions = log_policy.shape
    device = log_policy.device
    threshold_bits = _threshold_bits(thresholds, horizon, batch * n_samples, generator, log_policy)
    bits_dtype = threshold_bits.dtype
    width = _search_width(n_actions)
    n_rows = batch * n_states
    # int32 halves the memory traffic of the per-rollout index arithmetic, the bulk of a step.
    index_dtype = torch.int32 if n_rows * width < 2 ** 31 else torch.long
    # A rollout's policy row is its (window, state) row b * S + s.
    rollout_base = (torch.arange(batch, device=device, dtype=index_dtype) * n_states).repeat_interleave(n_samples)
    # successor[s, a] = next_state[s, a] in rows of W, so that the search's final position
    # (occupied row) * W + action also addresses the occupied rows' successors.
    successor = next_state.new_zeros(n_states, width, dtype=index_dtype)
    successor[:, :n_actions] = next_state
    # The rows of F_t (A - 1 entries each, the last F_t(A - 1 | s) = 1 left out) padded with +inf,
    # which no uniform passes, so the search never leaves its row.
    table = torch.full((n_rows, width), float("inf"), dtype=log_policy.dtype, device=device)
    table_bits = table.view(bits_dtype).view(-1)
    row_start = torch.empty(n_rows, dtype=index_dtype, device=device)
    rows = torch.empty(batch * n_samples, dtype=index_dtype, device=device)
    position = torch.empty_like(rows)
    probe = torch.empty(batch * n_samples, dtype=bits_dtype, device=device)
    # Step-major buffer, widened and returned as a transposed view: stacking the steps into the
    # last axis cost a quarter of the sampler's time.
    path = torch.empty(horizon + 1, batch * n_samples, dtype=index_dtype, device=device)
    path[0] = start_state.reshape(batch).repeat_interleave(n_samples)
    for t in range(horizon):
        torch.add(path[t], rollout_base, out=rows)
        occupied = torch.bincount(rows, minlength=n_rows).nonzero().squeeze(1)  # ascending rows
        n_occupied = len(occupied)
        state = occupied % n_states
        cumulative = policy_rows(log_policy, occupied // n_states, t, state).exp_().cumsum(dim=-1)  # (rows, A)
        torch.div(cumulative[:, :-1], cumulative[:, -1:], out=table[:n_occupied, :n_actions - 1])
        row_start[occupied] = torch.arange(0, n_occupied * width, width, dtype=index_dtype, device=device)
        torch.index_select(row_start, 0, rows, out=position)
        _search_rows(table_bits, threshold_bits[t], width, position, probe)
        torch.index_select(successor.index_select(0, state).view(-1), 0, position, out=path[t + 1])
    path = path.long()
    return path.t().view(batch, n_samples, horizon + 1)
