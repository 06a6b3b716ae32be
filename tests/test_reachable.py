"""Soft value iteration over the states reachable from the start (medirl.reachable) against the
whole table of medirl.mdp.soft_value_iteration."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from medirl.lattice import build_lattice
from medirl.mdp import policy_rows, rollout_thresholds, sample_paths, soft_value_iteration
from medirl.reachable import VECTOR_MULTIPLE, ReachablePlan, distance_order, start_policy
from medirl.variant import resolve_variant
from test_mdp import lattice_table, random_table

LATTICE = {"state_dims": ["x", "y"], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
           "forward_moves": 2, "side_moves": 1, "action_reward": True}

#: The paper's king moves on a lattice that reaches farther than 12 steps (15 cells ahead).
KING_MOVES = {"cell_scale": 1.0, "forward_moves": 1, "side_moves": 1, "cells_forward": 15, "cells_side": 4}


def _reachable_by_breadth_first_search(table: np.ndarray, start: int, steps: int) -> set[int]:
    """The states some sequence of at most ``steps`` moves from ``start`` ends in."""
    seen, frontier = {start}, {start}
    for _ in range(steps):
        frontier = {int(s) for state in frontier for s in table[state] if s >= 0} - seen
        seen |= frontier
    return seen


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_distance_order_puts_each_step_s_states_first_and_their_successors_in_the_next_prefix(seed):
    table = random_table(np.random.default_rng(seed), 40, 3, p_masked=0.2)
    order, sizes = distance_order(table, 5, 6)
    assert sorted(order.tolist()) == list(range(40))
    for t in range(7):
        prefix = set(order[:sizes[t]].tolist())
        assert prefix == _reachable_by_breadth_first_search(table.numpy(), 5, t)
        if t < 6:
            successors = table[order[:sizes[t]]].reshape(-1)
            assert set(successors[successors >= 0].tolist()) <= set(order[:sizes[t + 1]].tolist())


def _compare_at_reachable_states(policy, table_policy, plan, horizon, n_rows):
    for t in range(horizon):
        states = plan.order[:plan.sizes[t]]
        window = torch.arange(n_rows)[:, None]
        got = policy.rows(window, t, states[None, :].expand(n_rows, -1))
        want = table_policy[window, t, states[None, :]]
        assert torch.equal(torch.isinf(got), torch.isinf(want))  # the same moves unavailable
        finite = torch.isfinite(want)
        # The same recursion; only the scalar remainder of the table's exp/log can differ in the last bit.
        torch.testing.assert_close(got[finite], want[finite], rtol=2e-6, atol=1e-5)


@pytest.mark.parametrize(("gamma", "with_action_reward", "start", "horizon"),
                         [(1.0, True, 40, 5), (0.9, True, 40, 5), (1.0, False, 40, 5), (1.0, True, 0, 3)])
def test_the_start_policy_is_the_table_at_every_state_a_rollout_can_reach(gamma, with_action_reward, start, horizon):
    """From the centre every state is within the horizon; from a corner most are farther than it."""
    table = lattice_table(9)
    rng = np.random.default_rng(3)
    reward = torch.tensor(rng.normal(size=(7, 81)) * 2, dtype=torch.float32)
    action_reward = torch.tensor(rng.normal(size=(7, 9)), dtype=torch.float32) if with_action_reward else None
    plan = ReachablePlan.build(table, start, horizon)
    assert all(width % VECTOR_MULTIPLE == 0 for width in plan.widths)
    assert (plan.sizes[-1] == 81) == (start == 40)
    policy = start_policy(reward, plan, gamma, action_reward)
    table_policy = soft_value_iteration(reward, table, horizon, gamma, action_reward)
    _compare_at_reachable_states(policy, table_policy, plan, horizon, 7)
    assert policy.shape == (7, horizon, 81, 9)


@pytest.mark.parametrize("overrides", [{}, KING_MOVES])
def test_the_start_policy_s_rollouts_are_the_table_s_on_a_forecast_lattice(overrides):
    lattice = build_lattice(resolve_variant(LATTICE, overrides, "test").lattice)
    rewards = torch.tensor(np.random.default_rng(0).normal(size=(6, lattice.n_states)) * 3, dtype=torch.float32)
    move_rewards = torch.tensor(np.random.default_rng(1).normal(size=(6, lattice.next_state.shape[1])), dtype=torch.float32)
    plan = ReachablePlan.build(lattice.next_state, lattice.start_index, 12)
    policy = start_policy(rewards, plan, 1.0, move_rewards)
    table = soft_value_iteration(rewards, lattice.next_state, 12, 1.0, move_rewards)
    _compare_at_reachable_states(policy, table, plan, 12, 6)
    start = torch.full((6,), lattice.start_index)
    thresholds = rollout_thresholds(12, 6 * 400, torch.Generator().manual_seed(4))
    assert torch.equal(sample_paths(policy, lattice.next_state, start, 400, thresholds=thresholds),
                       sample_paths(table, lattice.next_state, start, 400, thresholds=thresholds))


def test_a_row_the_start_cannot_reach_by_that_step_is_an_error_not_a_number():
    table = lattice_table(7)
    plan = ReachablePlan.build(table, 24, 3)
    policy = start_policy(torch.zeros(2, 49), plan, 1.0)
    assert policy_rows(policy, torch.tensor([0]), 1, torch.tensor([24])).shape == (1, 9)
    with pytest.raises(ValueError, match="cannot reach"):
        policy_rows(policy, torch.tensor([0]), 1, torch.tensor([0]))  # three cells away from 24
    with pytest.raises(ValueError, match="shape"):
        start_policy(torch.zeros(49), plan, 1.0)


def _demonstration_loss(log_policy_rows, weights):
    """A loss that reads rows a rollout from the start reaches, as the MaxEnt loss does."""
    return (log_policy_rows * weights).sum()


@pytest.mark.parametrize(("table_kind", "gamma", "with_action_reward", "start", "horizon"),
                         [("lattice", 1.0, True, 40, 5), ("lattice", 0.9, False, 40, 5), ("lattice", 1.0, True, 0, 3),
                          ("random", 1.0, True, 5, 6), ("random", 0.9, False, 5, 4)])
def test_the_start_policy_s_gradient_is_the_table_s(table_kind, gamma, with_action_reward, start, horizon):
    """The backward pass over the reachable states against autograd-free soft_value_iteration's own backward,
    on a shift table (the push as a gather) and a random table (two predecessors: the scatter-add)."""
    rng = np.random.default_rng(7)
    if table_kind == "lattice":
        table = lattice_table(9)
    else:
        table = random_table(rng, 40, 3, p_masked=0.2)
    n_states, n_actions = table.shape
    plan = ReachablePlan.build(table, start, horizon)
    assert (plan.predecessors is None) == (table_kind == "random")
    reward = torch.tensor(rng.normal(size=(6, n_states)) * 2, dtype=torch.float64, requires_grad=True)
    action_reward = (torch.tensor(rng.normal(size=(6, n_actions)), dtype=torch.float64, requires_grad=True)
                     if with_action_reward else None)
    # Demonstration-like reads: at each step a few reachable states, every available action weighted.
    states = torch.stack([plan.order[torch.from_numpy(rng.integers(0, plan.sizes[t], size=(6, 3)))]
                          for t in range(horizon)], dim=1)  # (6, H, 3)
    window = torch.arange(6)[:, None, None]
    step = torch.arange(horizon)[None, :, None]
    weights = torch.tensor(rng.normal(size=(6, horizon, 3, n_actions)))
    got_rows = start_policy(reward, plan, gamma, action_reward).rows(window, step, states)
    want_rows = soft_value_iteration(reward, table, horizon, gamma, action_reward)[window, step, states]
    available = torch.isfinite(want_rows)
    assert torch.equal(available, torch.isfinite(got_rows))
    inputs = [reward] + ([action_reward] if with_action_reward else [])
    got = torch.autograd.grad(_demonstration_loss(got_rows[available], weights[available]), inputs)
    want = torch.autograd.grad(_demonstration_loss(want_rows[available], weights[available]), inputs)
    for g, w in zip(got, want):
        torch.testing.assert_close(g, w, rtol=1e-10, atol=1e-10)
    beyond = plan.order[plan.sizes[-1]:]
    assert torch.all(got[0][:, beyond] == 0)  # no row depends on a state farther than H moves


def test_the_plan_is_built_once_per_table():
    table = lattice_table(7)
    assert ReachablePlan.of(table, 24, 3) is ReachablePlan.of(table, 24, 3)
    assert ReachablePlan.of(table, 24, 2) is not ReachablePlan.of(table, 24, 3)
    assert ReachablePlan.of(table, 24, 3).start_index == 24
