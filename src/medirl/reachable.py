"""Soft value iteration over only the states that paths from the start can reach.

A forecast rolls out every window's policy from one start state (the lattice's origin), and a
demonstration, which the MaxEnt loss reads the policy along, starts there too. So at step ``t``
both read the policy only at states within ``t`` moves of it, and value iteration's step ``t``
needs ``V_{t+1}`` only at those states' successors, which lie within ``t + 1`` moves. On the
default lattice that is 1, 25, 81, .. of its 495 states at steps
0, 1, 2, ..: 55 % of the full recursion's ``H x S`` rows. :func:`start_policy` runs the
recursion of :func:`medirl.mdp.soft_value_iteration` (Ziebart 2008, Alg. 1, backward pass
in log space) on those states alone, numbered by their distance from the start so that
each step's states are a prefix. It is differentiable (the adjoints of
:func:`~medirl.mdp.soft_value_iteration`'s backward pass on the same states), so training's MaxEnt
loss runs on it too (:func:`medirl.train.batch_loss`).

Each step's work buffers are whole numbers of ``VECTOR_MULTIPLE`` entries, so that every
``exp`` and ``log`` runs on the vectorised path and gives each entry the same float
whatever the buffer's size. (On a buffer of another length torch computes the last few
entries with the scalar function, which can differ in the last bit; that is the only way
in which this policy can differ from :func:`~medirl.mdp.soft_value_iteration`'s table.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from medirl.mdp import _row_chunks, _soft_maximum, _soft_maximum_adjoint, _value_iteration_inputs
from medirl.transitions import Transitions, transitions_for

__all__ = ["VECTOR_MULTIPLE", "ReachablePlan", "StartPolicy", "distance_order", "start_policy"]

VECTOR_MULTIPLE = 32
"""Entries that each step's state count is padded to a multiple of: the entries one iteration
of torch's vectorised CPU loops takes (two vectors of 16 float32 lanes with AVX-512; fewer
with AVX2), so that no buffer leaves a remainder to the scalar function."""


def _padded(n: int) -> int:
    return -(-n // VECTOR_MULTIPLE) * VECTOR_MULTIPLE


def distance_order(next_state: torch.Tensor, start_index: int, horizon: int) -> tuple[torch.Tensor, list[int]]:
    """The states ordered by their least number of moves from ``start_index`` (ties by index), and
    ``sizes[t]`` ``t = 0 .. horizon``: how many lie within ``t`` moves (a prefix of the order).

    The successors of the states within ``t`` moves lie within ``t + 1``, so each step of the
    recursion reads only the next step's prefix."""
    n_states = next_state.shape[0]
    table = next_state.cpu()
    distance = torch.full((n_states,), horizon + 1, dtype=torch.long)
    distance[start_index] = 0
    frontier = torch.tensor([start_index])
    for t in range(1, horizon + 1):
        successors = table[frontier].reshape(-1)
        successors = successors[successors >= 0].unique()
        frontier = successors[distance[successors] > t]
        distance[frontier] = t
    order = torch.sort(distance, stable=True).indices
    sizes = [int((distance <= t).sum()) for t in range(horizon + 1)]
    return order.to(next_state.device), sizes


class StartPolicy:
    """The log-policy of :func:`start_policy`: for each of N reward maps and each step ``t``, the
    rows ``log pi_t(. | s)`` of the states ``s`` within ``t`` moves of the start, which is every
    row a rollout from the start can read.

    ``storage`` is ``(N, H, A, P)``, action-major as :func:`~medirl.mdp.soft_value_iteration`'s,
    over the states in the ``plan``'s order (:attr:`ReachablePlan.position` is the column of each
    state); step ``t`` fills its first ``plan.sizes[t]`` columns."""

    def __init__(self, storage: torch.Tensor, plan: "ReachablePlan") -> None:
        self.storage, self.plan = storage, plan

    @property
    def shape(self) -> torch.Size:
        """``(N, H, S, A)``: the shape of the whole table this policy is a part of."""
        n_rows, horizon, n_actions, _ = self.storage.shape
        return torch.Size((n_rows, horizon, self.plan.transitions.n_states, n_actions))

    @property
    def dtype(self) -> torch.dtype:
        return self.storage.dtype

    @property
    def device(self) -> torch.device:
        return self.storage.device

    def rows(self, window: torch.Tensor, step: torch.Tensor | int, state: torch.Tensor) -> torch.Tensor:
        """``log pi_step(. | state)`` of reward map ``window``, ``(..., A)`` over the broadcast shape of
        the long index tensors (``step`` may be an int): the table's ``[window, step, state]``.

        Raises:
            ValueError: for a state farther than ``step`` moves from the start (not computed).
        """
        column = self.plan.position[state]
        if bool((column >= self.plan.size_tensor[step]).any()):
            raise ValueError("StartPolicy.rows: a state that a rollout from the start cannot reach by that step")
        return self.storage[window, step, :, column]


@dataclass(frozen=True)
class ReachablePlan:
    """What :func:`start_policy` needs of a transition table, a start state and a horizon, built once
    per forecast (:meth:`build`)."""

    next_state: torch.Tensor
    """``(S, A)`` the transition table (:mod:`medirl.transitions`)."""
    transitions: Transitions
    position: torch.Tensor
    """``(S,)`` the column of each state in :func:`distance_order`."""
    order: torch.Tensor
    """``(S,)`` the states by their distance from the start."""
    sizes: list[int]
    """``sizes[t]``: the states within ``t`` moves, ``t = 0 .. H``."""
    size_tensor: torch.Tensor
    """:attr:`sizes` as a tensor on the table's device (:meth:`StartPolicy.rows` checks rows against it)."""
    successors: list[torch.Tensor]
    """Per step ``t < H``: the flat ``(A * widths[t])`` value-buffer columns the step pulls, action-major
    over the first ``widths[t]`` states of the order: a successor's column, the ``-inf`` last column
    for an unavailable move, column 0 for a padding state (finite, discarded)."""
    predecessors: list[torch.Tensor] | None
    """Per step ``t < H``: for each move ``a`` and each of the first ``widths[t + 1]`` states, the entry
    ``a * widths[t] + column`` of the step's flat flow whose move ``a`` leads there from a state within
    ``t`` moves, else ``A * widths[t]`` (a zero entry): the gradient's push as a gather
    (:class:`medirl.transitions.Transitions`). None where some state has two predecessors under
    one move; the push is then a scatter-add over :attr:`successors`."""

    @property
    def horizon(self) -> int:
        return len(self.sizes) - 1

    @property
    def start_index(self) -> int:
        """The start state: the one state within 0 moves."""
        return int(self.order[0])

    @property
    def widths(self) -> list[int]:
        """``sizes[t]`` rounded up to a multiple of :data:`VECTOR_MULTIPLE`."""
        return [_padded(size) for size in self.sizes]

    @classmethod
    def build(cls, next_state: torch.Tensor, start_index: int, horizon: int) -> "ReachablePlan":
        transitions = transitions_for(next_state)
        n_actions, n_states = transitions.n_actions, transitions.n_states
        order, sizes = distance_order(next_state, start_index, horizon)
        position = torch.empty_like(order)
        position[order] = torch.arange(n_states, device=order.device)
        widths = [_padded(size) for size in sizes]
        value_width = widths[-1] + 1  # the values over the padded order, then the -inf column
        action_major = transitions.successor.view(n_actions, n_states)  # index S where unavailable
        moved = torch.cat([position, position.new_tensor([value_width - 1])])[action_major[:, order]]  # (A, S)
        successors = []
        for size, width in zip(sizes[:-1], widths[:-1]):
            table = moved.new_zeros(n_actions, width)
            table[:, :size] = moved[:, :size]
            successors.append(table.reshape(-1))
        predecessors = None
        if transitions.predecessor is not None:  # each (move, state) has at most one predecessor
            predecessors = []
            for t in range(horizon):
                move = torch.arange(n_actions, device=order.device)[:, None].expand(-1, sizes[t])
                entry = move * widths[t] + torch.arange(sizes[t], device=order.device)
                target = moved[:, :sizes[t]]
                available = target < value_width - 1
                table = moved.new_full((n_actions, widths[t + 1]), n_actions * widths[t])
                table[move[available], target[available]] = entry[available]
                predecessors.append(table.reshape(-1))
        return cls(next_state, transitions, position, order, sizes, torch.tensor(sizes, device=order.device),
                   successors, predecessors)

    @classmethod
    def of(cls, next_state: torch.Tensor, start_index: int, horizon: int) -> "ReachablePlan":
        """:meth:`build`, once per transition table, start and horizon: kept with the table's cached
        :class:`~medirl.transitions.Transitions` (training asks for the same plan at every batch)."""
        plans = transitions_for(next_state).derived
        key = (cls, start_index, horizon)
        if key not in plans:
            plans[key] = cls.build(next_state, start_index, horizon)
        return plans[key]


def start_policy(reward: torch.Tensor, plan: ReachablePlan, gamma: float,
                 action_reward: torch.Tensor | None = None) -> StartPolicy:
    """:func:`medirl.mdp.soft_value_iteration` of ``(N, S)`` rewards at the states a rollout from the
    plan's start can reach by each step. With ``c_t(s, a) = r(a) + gamma * V_{t+1}(next_state[s, a])``:
    ``V_H = R``, ``log pi_t = (c_t - max_a c_t) - log sum_a exp(c_t - max_a c_t)`` and
    ``V_t = R + max_a c_t + log sum_a exp(c_t - max_a c_t)``, step ``t`` over the states within ``t``
    moves (:func:`distance_order`).

    Differentiable with respect to ``reward`` and ``action_reward`` (first order; the backward pass of
    :func:`~medirl.mdp.soft_value_iteration` on the same states, :class:`_StartValueIteration`): the
    MaxEnt loss reads the policy only along demonstrations from the start, so training needs no
    other row. A state farther than ``H`` moves gets no gradient: no row of the policy depends on it."""
    if reward.dim() != 2:
        raise ValueError(f"start_policy: reward must have shape (N, S), got {tuple(reward.shape)}")
    _, _, reward, action_reward = _value_iteration_inputs(reward, plan.next_state, plan.horizon, gamma,
                                                          action_reward)
    return StartPolicy(_StartValueIteration.apply(reward, action_reward, plan, float(gamma)), plan)


class _StartValueIteration(torch.autograd.Function):
    """:func:`start_policy`'s recursion, ``(N, S)`` rewards to the ``(N, H, A, P)`` storage of a
    :class:`StartPolicy`, with the adjoints of :class:`medirl.mdp._SoftValueIteration` restricted to the
    same states: swept from t = 0 (``dL/dV_0 = 0``) to H over the states within ``t`` moves,

        dL/dc_t(s, a)    = G_t(s, a) + pi_t(a | s) * (dL/dV_t(s) - sum_a' G_t(s, a'))
        dL/dV_{t+1}(s')  = gamma * sum_{s, a : next_state[s, a] = s'} dL/dc_t(s, a)
        dL/dR(s)         = sum_{t=0..H} dL/dV_t(s)

    The padding columns of a step are states the loss does not read there (G = 0) and that no state of
    the step before leads to (dL/dV = 0), so their adjoints are exactly 0 and add nothing."""

    @staticmethod
    def forward(ctx, reward, action_reward, plan, gamma):
        storage = _start_values(reward, action_reward, plan, gamma)
        ctx.save_for_backward(storage)
        ctx.plan, ctx.gamma, ctx.n_states = plan, gamma, reward.shape[1]
        ctx.has_action_reward = action_reward is not None
        return storage

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_storage):
        (storage,) = ctx.saved_tensors
        plan, gamma = ctx.plan, ctx.gamma
        widths, sizes = plan.widths, plan.sizes
        n_rows, horizon, n_actions, step_width = storage.shape
        grad_ordered = storage.new_zeros(n_rows, widths[-1])
        grad_action = storage.new_zeros(n_rows, n_actions) if ctx.has_action_reward else None
        chunks, size = _row_chunks(n_rows, plan.transitions)
        flow_buffer = storage.new_empty(size * (n_actions * step_width + 1))
        policy_buffer = storage.new_empty(size * n_actions * step_width)
        gathered_buffer = storage.new_empty(size * n_actions * widths[-1])  # a step's pushed flow, up to step H
        for rows in chunks:
            n = rows.stop - rows.start
            grad_value = storage.new_zeros(n, widths[0])  # dL/dV_0 = 0
            for t in range(horizon):
                width, next_width = widths[t], widths[t + 1]
                grad_ordered[rows, :width] += grad_value
                flat_flow = flow_buffer[:n * (n_actions * width + 1)].view(n, n_actions * width + 1)
                flat_flow[:, -1] = 0.0
                flow = flat_flow[:, :-1].view(n, n_actions, width)
                flow.copy_(grad_storage[rows, t, :, :width])
                _soft_maximum_adjoint(flow, storage[rows, t, :, :width], grad_value,
                                      policy_buffer[:n * n_actions * width].view(n, n_actions, width))
                if grad_action is not None:  # c_t(s, a) = r(a) + gamma V_{t+1}(s'): dL/dr(a) = sum_{t,s} dL/dc_t
                    grad_action[rows] += flow.sum(dim=-1)
                grad_value = _push(flat_flow, plan, t, widths, gathered_buffer[:n * n_actions * next_width])
                if gamma != 1.0:
                    grad_value.mul_(gamma)
            grad_ordered[rows] += grad_value  # V_H = R
        grad_reward = storage.new_zeros(n_rows, ctx.n_states)
        grad_reward[:, plan.order[:sizes[-1]]] = grad_ordered[:, :sizes[-1]]
        return grad_reward, grad_action, None, None


def _push(flat_flow: torch.Tensor, plan: ReachablePlan, t: int, widths: list[int], gathered: torch.Tensor) -> torch.Tensor:
    """``(n, A * widths[t] + 1)`` flow of step ``t`` (its last entry 0) summed into the successors:
    ``(n, widths[t + 1])``, the states of step ``t + 1`` (``widths``: the plan's); ``gathered`` is a work buffer."""
    n, next_width = flat_flow.shape[0], widths[t + 1]
    if plan.predecessors is not None:
        out = gathered.view(n, -1)
        torch.index_select(flat_flow, -1, plan.predecessors[t], out=out)
        return out.view(n, -1, next_width).sum(dim=-2)
    totals = flat_flow.new_zeros(n, widths[-1] + 1)  # the last column takes unavailable moves
    totals.index_add_(-1, plan.successors[t], flat_flow[:, :-1])
    return totals[:, :next_width]


def _start_values(reward: torch.Tensor, action_reward: torch.Tensor | None, plan: ReachablePlan,
                  gamma: float) -> torch.Tensor:
    """The forward recursion of :func:`start_policy`: the ``(N, H, A, P)`` storage of its :class:`StartPolicy`."""
    transitions, horizon, widths = plan.transitions, plan.horizon, plan.widths
    n_rows = reward.shape[0]
    n_actions, step_width = transitions.n_actions, max(widths[:-1])
    storage = reward.new_empty(n_rows, horizon, n_actions, step_width)
    # V_H is read only within H moves: the states beyond (a lattice that reaches farther) are left out.
    ordered_reward = reward.new_zeros(n_rows, widths[-1])
    ordered_reward[:, :plan.sizes[-1]] = reward[:, plan.order[:plan.sizes[-1]]]
    chunks, size = _row_chunks(n_rows, transitions)
    value_buffer = reward.new_zeros(size, widths[-1] + 1)
    value_buffer[:, -1] = -math.inf
    work = reward.new_empty(2, size * n_actions * step_width)
    row_max_buffer, log_normaliser_buffer = reward.new_empty(2, size * step_width)
    for rows in chunks:
        n = rows.stop - rows.start
        padded_value = value_buffer[:n]
        chunk_reward = ordered_reward[rows]
        padded_value[:, :-1] = chunk_reward  # V_H
        chunk_action_reward = None if action_reward is None else action_reward[rows].unsqueeze(-1)
        for t in reversed(range(horizon)):
            width = widths[t]
            if gamma != 1.0:
                padded_value[:, :-1].mul_(gamma)
            continuation = work[0, :n * n_actions * width].view(n, n_actions, width)
            exponential = work[1, :n * n_actions * width].view(n, n_actions, width)
            row_max = row_max_buffer[:n * width].view(n, 1, width)
            log_normaliser = log_normaliser_buffer[:n * width].view(n, 1, width)
            torch.index_select(padded_value, -1, plan.successors[t], out=continuation.view(n, -1))
            _soft_maximum(continuation, chunk_action_reward, exponential, row_max, log_normaliser)
            torch.sub(continuation, log_normaliser, out=storage[rows, t, :, :width])
            torch.add(chunk_reward[:, :width], row_max.add_(log_normaliser).squeeze(-2),
                      out=padded_value[:, :width])  # V_t over the step's states
    return storage
