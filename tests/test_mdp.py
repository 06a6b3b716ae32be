"""Tests of the tabular MaxEnt core (medirl.mdp).

Two independent oracles: brute-force enumeration of every action sequence
(gamma = 1, where the MaxEnt path distribution is P(a_0..a_{H-1}) ∝ exp(sum_t R(s_t)))
and the per-state Python-loop transcription in medirl.mdp_reference (any gamma).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from medirl import mdp
from medirl.mdp import sample_paths, soft_value_iteration, state_distribution_per_step, state_visitation
from medirl.mdp_reference import (
    soft_value_iteration_loops,
    state_distribution_per_step_loops,
    state_visitation_loops,
)
from medirl.transitions import Transitions

DOUBLE = torch.float64


def random_table(rng: np.random.Generator, n_states: int, n_actions: int, p_masked: float = 0.3) -> torch.Tensor:
    """Random deterministic (S, A) table, some actions masked, every state keeps one action."""
    table = rng.integers(0, n_states, size=(n_states, n_actions))
    table[rng.random((n_states, n_actions)) < p_masked] = -1
    for s in range(n_states):
        if (table[s] < 0).all():
            table[s, rng.integers(n_actions)] = rng.integers(n_states)
    return torch.as_tensor(table, dtype=torch.long)


def lattice_table(side: int) -> torch.Tensor:
    """side x side grid, 8 king moves plus stay, -1 off the border (each action injective)."""
    moves = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    table = torch.full((side * side, len(moves)), -1, dtype=torch.long)
    for x in range(side):
        for y in range(side):
            for a, (dx, dy) in enumerate(moves):
                if 0 <= x + dx < side and 0 <= y + dy < side:
                    table[x * side + y, a] = (x + dx) * side + (y + dy)
    return table


def enumerate_paths(reward: np.ndarray, table: np.ndarray, s0: int, horizon: int, action_reward=None):
    """All feasible action sequences from s0 with their MaxEnt probability (gamma = 1):
    P ∝ exp(sum_t R(s_t) + sum_t r(a_t)), r = ``action_reward`` (0 when None)."""
    bonus = np.zeros(table.shape[1]) if action_reward is None else np.asarray(action_reward)
    paths = []
    for actions in itertools.product(range(table.shape[1]), repeat=horizon):
        states = [s0]
        for a in actions:
            nxt = table[states[-1], a]
            if nxt < 0:
                break
            states.append(int(nxt))
        else:
            paths.append((actions, states,
                          sum(reward[s] for s in states) + sum(bonus[a] for a in actions)))
    top = max(score for _, _, score in paths)
    z = sum(math.exp(score - top) for _, _, score in paths)
    return [(actions, states, math.exp(score - top) / z) for actions, states, score in paths]


MDP_CASES = [(1, 1, 1), (2, 2, 3), (4, 3, 2), (5, 2, 4), (6, 3, 3), (6, 3, 4), (3, 3, 1)]


@pytest.mark.parametrize(("n_states", "n_actions", "horizon"), MDP_CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_gamma_one_matches_enumeration(n_states, n_actions, horizon, seed):
    rng = np.random.default_rng(seed)
    table = random_table(rng, n_states, n_actions)
    reward = rng.normal(scale=2.0, size=n_states)
    start = rng.dirichlet(np.ones(n_states))
    log_policy = soft_value_iteration(torch.tensor(reward), table, horizon, 1.0)
    assert log_policy.shape == (horizon, n_states, n_actions)

    expected_steps = np.zeros((horizon + 1, n_states))
    for s0 in range(n_states):
        for actions, states, prob in enumerate_paths(reward, table.numpy(), s0, horizon):
            # The probability of each full action sequence is the product of the policy steps.
            path_log_prob = sum(float(log_policy[t, states[t], a]) for t, a in enumerate(actions))
            assert math.exp(path_log_prob) == pytest.approx(prob, rel=1e-9, abs=1e-12)
            for t, s in enumerate(states):
                expected_steps[t, s] += start[s0] * prob

    steps = state_distribution_per_step(log_policy, table, torch.tensor(start))
    np.testing.assert_allclose(steps.numpy(), expected_steps, rtol=1e-9, atol=1e-12)
    visits = state_visitation(log_policy, table, torch.tensor(start))
    np.testing.assert_allclose(visits.numpy(), expected_steps.sum(axis=0), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("gamma", [0.01, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_per_state_loops(gamma, seed):
    rng = np.random.default_rng(seed)
    n_states, n_actions, horizon = 7, 4, 5
    table = random_table(rng, n_states, n_actions)
    reward = rng.normal(scale=3.0, size=n_states)
    start = rng.dirichlet(np.ones(n_states))
    log_policy = soft_value_iteration(torch.tensor(reward), table, horizon, gamma)
    expected = np.array(soft_value_iteration_loops(reward.tolist(), table.tolist(), horizon, gamma))
    np.testing.assert_array_equal(np.isneginf(log_policy.numpy()), np.isneginf(expected))
    available = ~np.isneginf(expected)
    np.testing.assert_allclose(log_policy.numpy()[available], expected[available], rtol=1e-10, atol=1e-12)

    steps = state_distribution_per_step(log_policy, table, torch.tensor(start))
    expected_steps = state_distribution_per_step_loops(expected.tolist(), table.tolist(), start.tolist())
    np.testing.assert_allclose(steps.numpy(), np.array(expected_steps), rtol=1e-10, atol=1e-12)
    visits = state_visitation(log_policy, table, torch.tensor(start))
    expected_visits = state_visitation_loops(expected.tolist(), table.tolist(), start.tolist())
    np.testing.assert_allclose(visits.numpy(), np.array(expected_visits), rtol=1e-10, atol=1e-12)


def test_lattice_matches_per_state_loops():
    """A lattice table (each action injective) against the oracle, float32 and float64."""
    table = lattice_table(5)
    rng = np.random.default_rng(3)
    reward = rng.normal(size=table.shape[0])
    start = np.zeros(table.shape[0])
    start[12] = 1.0
    expected = np.array(soft_value_iteration_loops(reward.tolist(), table.tolist(), 6, 0.8))
    expected_visits = np.array(state_visitation_loops(expected.tolist(), table.tolist(), start.tolist()))
    for dtype, tol in ((torch.float64, 1e-10), (torch.float32, 1e-4)):
        log_policy = soft_value_iteration(torch.tensor(reward, dtype=dtype), table, 6, 0.8)
        available = ~np.isneginf(expected)
        np.testing.assert_allclose(log_policy.numpy()[available], expected[available], rtol=tol, atol=tol)
        visits = state_visitation(log_policy, table, torch.tensor(start, dtype=dtype))
        np.testing.assert_allclose(visits.numpy(), expected_visits, rtol=tol, atol=tol)


def check_invariants(log_policy: torch.Tensor, table: torch.Tensor, start: torch.Tensor, tol: float):
    """Normalised rows, -inf exactly where unavailable, per-step sums 1, visits sum H + 1."""
    horizon = log_policy.shape[-3]
    unavailable = (table < 0).expand_as(log_policy)
    assert not torch.isnan(log_policy).any()
    assert torch.isneginf(log_policy[unavailable]).all()
    assert torch.isfinite(log_policy[~unavailable]).all()
    row_sums = log_policy.exp().sum(dim=-1)
    torch.testing.assert_close(row_sums, torch.ones_like(row_sums), rtol=0, atol=tol)
    steps = state_distribution_per_step(log_policy, table, start)
    assert torch.isfinite(steps).all() and (steps >= 0).all()
    step_sums = steps.sum(dim=-1)
    torch.testing.assert_close(step_sums, torch.ones_like(step_sums), rtol=0, atol=tol)
    visits = state_visitation(log_policy, table, start)
    assert torch.isfinite(visits).all()
    torch.testing.assert_close(
        visits.sum(dim=-1), torch.full_like(visits.sum(dim=-1), horizon + 1.0), rtol=tol, atol=0
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("magnitude", [1e4, -1e4])
@pytest.mark.parametrize("gamma", [1.0, 0.5])
def test_large_rewards_stay_finite(dtype, magnitude, gamma):
    rng = np.random.default_rng(4)
    for table in (lattice_table(4), random_table(rng, 6, 3)):
        n_states = table.shape[0]
        signs = torch.tensor(rng.choice([-1.0, 1.0], size=(3, n_states)), dtype=dtype)
        rewards = torch.cat([torch.full((1, n_states), magnitude, dtype=dtype), magnitude * signs])
        rewards.requires_grad_(True)
        start = torch.zeros(n_states, dtype=dtype)
        start[0] = 1.0
        log_policy = soft_value_iteration(rewards, table, 8, gamma)
        check_invariants(log_policy.detach(), table, start, tol=1e-4)
        visits = state_visitation(log_policy, table, start)
        available = table >= 0
        loss = (visits * torch.arange(n_states, dtype=dtype)).sum() - log_policy[..., available].sum()
        loss.backward()
        assert torch.isfinite(rewards.grad).all()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n_states=st.integers(1, 6),
    n_actions=st.integers(1, 3),
    horizon=st.integers(1, 4),
    gamma=st.floats(0.01, 1.0),
    scale=st.sampled_from([0.1, 10.0, 1e3]),
    seed=st.integers(0, 2**32 - 1),
)
def test_invariants_property(n_states, n_actions, horizon, gamma, scale, seed):
    rng = np.random.default_rng(seed)
    table = random_table(rng, n_states, n_actions, p_masked=0.5)
    reward = torch.tensor(rng.normal(scale=scale, size=(2, n_states)))
    start = torch.tensor(rng.dirichlet(np.ones(n_states)))
    log_policy = soft_value_iteration(reward, table, horizon, gamma)
    assert log_policy.shape == (2, horizon, n_states, n_actions)
    check_invariants(log_policy, table, start, tol=1e-9)


def test_batch_shapes_and_start_broadcasting():
    rng = np.random.default_rng(5)
    table = random_table(rng, 6, 3)
    rewards = torch.tensor(rng.normal(size=(2, 3, 6)))
    log_policy = soft_value_iteration(rewards, table, 4, 0.9)
    assert log_policy.shape == (2, 3, 4, 6, 3)
    starts = torch.tensor(rng.dirichlet(np.ones(6), size=(2, 3)))
    # Each batch element equals the unbatched computation.
    for i, j in itertools.product(range(2), range(3)):
        single = soft_value_iteration(rewards[i, j], table, 4, 0.9)
        torch.testing.assert_close(log_policy[i, j], single, rtol=0, atol=1e-12)
        torch.testing.assert_close(
            state_visitation(log_policy, table, starts)[i, j],
            state_visitation(single, table, starts[i, j]),
            rtol=0,
            atol=1e-12,
        )
    shared = starts[0, 0]
    for start, expected_shape in (
        (shared, (2, 3)),  # one start for the whole batch
        (starts[:, :1], (2, 3)),  # (2, 1, S) broadcast over the second axis
        (starts[0], (2, 3)),  # (3, S) broadcast over the first axis
        (starts.unsqueeze(0).expand(4, 2, 3, 6), (4, 2, 3)),  # start batch larger than the policy
    ):
        steps = state_distribution_per_step(log_policy, table, start)
        assert steps.shape == (*expected_shape, 5, 6)
        visits = state_visitation(log_policy, table, start)
        assert visits.shape == (*expected_shape, 6)
        full = start.expand(*expected_shape, 6)
        for index in itertools.product(*(range(n) for n in expected_shape)):
            torch.testing.assert_close(
                visits[index], state_visitation(log_policy[index[-2:]], table, full[index]), rtol=0, atol=1e-12
            )


def expert_counts(states: list[int], n_states: int) -> torch.Tensor:
    counts = torch.zeros(n_states, dtype=DOUBLE)
    for s in states:
        counts[s] += 1.0
    return counts


@pytest.mark.parametrize("seed", range(4))
def test_nll_gradient_is_expected_minus_expert_visits(seed):
    """d/dR of -sum_t log pi_t(a_t|s_t) = E[mu] - mu_D at gamma = 1 (Wulfmeier 2015, Eq. 8)."""
    rng = np.random.default_rng(seed)
    table = lattice_table(3) if seed % 2 == 0 else random_table(rng, 6, 3)
    n_states, horizon = table.shape[0], 4
    for _ in range(3):  # several expert paths per MDP
        reward = torch.tensor(rng.normal(size=n_states), requires_grad=True)
        s0 = int(rng.integers(n_states))
        states, actions = [s0], []
        for _ in range(horizon):
            a = int(rng.choice(np.flatnonzero(table[states[-1]].numpy() >= 0)))
            actions.append(a)
            states.append(int(table[states[-1], a]))
        log_policy = soft_value_iteration(reward, table, horizon, 1.0)
        nll = -sum(log_policy[t, states[t], a] for t, a in enumerate(actions))
        (gradient,) = torch.autograd.grad(nll, reward)
        start = torch.zeros(n_states, dtype=DOUBLE)
        start[s0] = 1.0
        expected = state_visitation(log_policy.detach(), table, start) - expert_counts(states, n_states)
        torch.testing.assert_close(gradient, expected, rtol=1e-9, atol=1e-12)
        # The same gradient from enumeration: E[mu] under the exact path distribution.
        enumerated = torch.zeros(n_states, dtype=DOUBLE)
        for _, path_states, prob in enumerate_paths(reward.detach().numpy(), table.numpy(), s0, horizon):
            enumerated += prob * expert_counts(path_states, n_states)
        torch.testing.assert_close(gradient, enumerated - expert_counts(states, n_states), rtol=1e-9, atol=1e-12)


def test_gradient_through_visitation_matches_finite_differences():
    """Training backpropagates through both functions: check autograd against central differences."""
    table = random_table(np.random.default_rng(6), 5, 3)
    weights = torch.linspace(-1.0, 1.0, 5, dtype=DOUBLE)
    start = torch.full((5,), 0.2, dtype=DOUBLE)

    def objective(reward):
        return (state_visitation(soft_value_iteration(reward, table, 3, 0.7), table, start) * weights).sum()

    reward = torch.tensor(np.random.default_rng(7).normal(size=5), requires_grad=True)
    assert torch.autograd.gradcheck(objective, (reward,))


def non_injective_table() -> torch.Tensor:
    """Action 0 sends states 0, 1 and 2 to state 3: a successor with several predecessors."""
    return torch.tensor([[3, 1], [3, -1], [3, 0], [0, 2], [4, -1]])


def test_push_paths_predecessor_gather_and_scatter():
    """Lattices take the predecessor-gather path, other tables the scatter path; both match the oracle."""
    assert Transitions(lattice_table(3)).predecessor is not None
    assert Transitions(non_injective_table()).predecessor is None
    rng = np.random.default_rng(9)
    for table in (lattice_table(3), non_injective_table()):
        reward = rng.normal(size=table.shape[0])
        start = rng.dirichlet(np.ones(table.shape[0]))
        expected = soft_value_iteration_loops(reward.tolist(), table.tolist(), 4, 0.6)
        log_policy = soft_value_iteration(torch.tensor(reward), table, 4, 0.6)
        visits = state_visitation(log_policy, table, torch.tensor(start))
        np.testing.assert_allclose(
            visits.numpy(), state_visitation_loops(expected, table.tolist(), start.tolist()), rtol=1e-10, atol=1e-12
        )

        def objective(reward, start):
            steps = state_distribution_per_step(soft_value_iteration(reward, table, 3, 0.6), table, start)
            return (steps * torch.arange(steps.numel(), dtype=DOUBLE).reshape(steps.shape).sin()).sum()

        inputs = (torch.tensor(reward, requires_grad=True), torch.tensor(start, requires_grad=True))
        assert torch.autograd.gradcheck(objective, inputs)


def test_any_log_policy_layout_gives_the_same_result_and_gradient():
    """The log-policy is a transposed view; a contiguous copy or a slice must work the same."""
    table = lattice_table(4)
    reward = torch.tensor(np.random.default_rng(10).normal(size=(3, 16)))
    start = torch.full((16,), 1.0 / 16, dtype=DOUBLE)
    weights = torch.linspace(-1.0, 1.0, 16, dtype=DOUBLE)
    log_policy = soft_value_iteration(reward, table, 5, 0.9)
    for variant in (log_policy.contiguous(), log_policy.clone(memory_format=torch.contiguous_format)[:, 1:4]):
        full = log_policy if variant.shape[1] == 5 else log_policy[:, 1:4]
        torch.testing.assert_close(
            state_distribution_per_step(variant, table, start), state_distribution_per_step(full, table, start)
        )
        leaf_a, leaf_b = variant.detach().requires_grad_(True), full.detach().requires_grad_(True)
        (state_visitation(leaf_a, table, start) * weights).sum().backward()
        (state_visitation(leaf_b, table, start) * weights).sum().backward()
        torch.testing.assert_close(leaf_a.grad, leaf_b.grad)
    # A contiguous incoming gradient (e.g. from indexing) reaches the reward correctly.
    leaf = reward.clone().requires_grad_(True)
    soft_value_iteration(leaf, table, 5, 0.9).contiguous()[:, 2, 5, 1].sum().backward()
    leaf_ref = reward.clone().requires_grad_(True)
    soft_value_iteration(leaf_ref, table, 5, 0.9)[:, 2, 5, 1].sum().backward()
    torch.testing.assert_close(leaf.grad, leaf_ref.grad)


@pytest.mark.parametrize("chunk_elements", [1, 2 * 9 * 9 + 5])
def test_row_chunking_matches_unchunked(monkeypatch, chunk_elements):
    """Rows are processed in cache-sized chunks; chunk size must not change results or gradients."""
    table = lattice_table(3)  # A * S = 81: chunks of 1 row, or of 2 rows with a shorter last chunk
    rng = np.random.default_rng(13)
    reward = torch.tensor(rng.normal(size=(5, 9)), requires_grad=True)
    start = torch.tensor(rng.dirichlet(np.ones(9), size=5), requires_grad=True)
    weights = torch.tensor(rng.normal(size=(5, 9)))

    def run():
        log_policy = soft_value_iteration(reward, table, 4, 0.8)
        visits = state_visitation(log_policy, table, start)
        loss = (visits * weights).sum() + log_policy[:, 1, 4, 2].sum()
        return (log_policy.detach(), visits.detach(), *torch.autograd.grad(loss, (reward, start)))

    expected = run()
    monkeypatch.setattr(mdp, "_CHUNK_ELEMENTS", chunk_elements)
    assert len(mdp._row_chunks(5, Transitions(table))[0]) == (5 if chunk_elements == 1 else 3)
    for got, want in zip(run(), expected):
        torch.testing.assert_close(got, want, rtol=0, atol=1e-12)


def test_transition_tables_follow_in_place_changes():
    """The cached index tables must not outlive an in-place edit of next_state."""
    table = lattice_table(3)
    reward = torch.tensor(np.random.default_rng(11).normal(size=9))
    soft_value_iteration(reward, table, 3, 1.0)
    table[4, 1] = -1  # remove one move from the centre cell
    expected = np.array(soft_value_iteration_loops(reward.tolist(), table.tolist(), 3, 1.0))
    log_policy = soft_value_iteration(reward, table, 3, 1.0).numpy()
    np.testing.assert_array_equal(np.isneginf(log_policy), np.isneginf(expected))
    table[4, 1] = -5
    with pytest.raises(ValueError, match=r"\[-1, 9\)"):
        soft_value_iteration(reward, table, 3, 1.0)


def test_works_under_inference_mode():
    """predict may run under torch.inference_mode(), where tables have no version counter."""
    reward = torch.tensor(np.random.default_rng(12).normal(size=9))
    expected = state_visitation(soft_value_iteration(reward, lattice_table(3), 3, 0.9), lattice_table(3), reward.softmax(0))
    with torch.inference_mode():
        table = lattice_table(3).clone()
        visits = state_visitation(soft_value_iteration(reward, table, 3, 0.9), table, reward.softmax(0))
    torch.testing.assert_close(visits, expected)


def test_sample_paths_reproducible_feasible_and_distributed():
    table = lattice_table(4)
    n_states, horizon = table.shape[0], 5
    rewards = torch.tensor(np.random.default_rng(8).normal(size=(2, n_states)), dtype=torch.float32)
    log_policy = soft_value_iteration(rewards, table, horizon, 0.9)
    start_state = torch.tensor([5, 10])

    def draw(seed, n):
        return sample_paths(log_policy, table, start_state, n, torch.Generator().manual_seed(seed))

    paths = draw(11, 20000)
    assert paths.shape == (2, 20000, horizon + 1) and paths.dtype == torch.long
    torch.testing.assert_close(paths, draw(11, 20000), rtol=0, atol=0)
    assert not torch.equal(paths, draw(12, 20000))
    assert (paths[:, :, 0] == start_state[:, None]).all()
    # Every step is one available move: s_{t+1} is among next_state[s_t, available].
    reachable = (table[paths[..., :-1]] == paths[..., 1:, None]).any(dim=-1)
    assert reachable.all()
    start = torch.nn.functional.one_hot(start_state, n_states).float()
    expected = state_distribution_per_step(log_policy, table, start)  # (2, H+1, S)
    empirical = torch.nn.functional.one_hot(paths, n_states).float().mean(dim=1)  # (2, H+1, S)
    # 20000 draws: the standard error of a frequency is at most 0.0035.
    torch.testing.assert_close(empirical, expected, rtol=0, atol=0.02)


def test_argument_checks():
    table = lattice_table(2)
    reward = torch.zeros(4)
    with pytest.raises(ValueError, match="horizon"):
        soft_value_iteration(reward, table, 0, 1.0)
    for gamma in (0.0, -0.5, 1.5):
        with pytest.raises(ValueError, match="gamma"):
            soft_value_iteration(reward, table, 2, gamma)
    with pytest.raises(ValueError, match="5 states"):
        soft_value_iteration(torch.zeros(5), table, 2, 1.0)
    with pytest.raises(ValueError, match="without any available action"):
        soft_value_iteration(torch.zeros(2), torch.tensor([[1], [-1]]), 2, 1.0)
    log_policy = soft_value_iteration(reward, table, 2, 1.0)
    with pytest.raises(ValueError, match=r"\(B, H, S, A\)"):
        sample_paths(log_policy, table, torch.tensor(0), 3)
    with pytest.raises(ValueError, match=r"\(\.\.\., H, 4, 9\)"):
        state_distribution_per_step(log_policy[..., :5], table, torch.zeros(4))
    with pytest.raises(ValueError, match=r"start must have shape \(\.\.\., 4\)"):
        state_visitation(log_policy, table, torch.zeros(3))
    # The index tables live on next_state's device (meta stands in for a GPU here).
    with pytest.raises(ValueError, match="reward is on meta but next_state is on cpu"):
        soft_value_iteration(torch.zeros(4, device="meta"), table, 2, 1.0)
    with pytest.raises(ValueError, match="start is on meta"):
        state_visitation(log_policy, table, torch.zeros(4, device="meta"))


# --- action rewards r(a): Q_t(s, a) = R(s) + r(a) + gamma V_{t+1}(s') -----------------------------


@pytest.mark.parametrize(("n_states", "n_actions", "horizon"), [(2, 2, 3), (4, 3, 2), (5, 3, 3), (6, 4, 3)])
@pytest.mark.parametrize("seed", [0, 1])
def test_action_reward_matches_enumeration(n_states, n_actions, horizon, seed):
    """P(path) ∝ exp(sum_t R(s_t) + sum_t r(a_t)) for every path of a random MDP."""
    rng = np.random.default_rng(seed)
    table = random_table(rng, n_states, n_actions)
    reward = rng.normal(scale=2.0, size=n_states)
    action_reward = rng.normal(scale=2.0, size=n_actions)
    log_policy = soft_value_iteration(torch.tensor(reward), table, horizon, 1.0, torch.tensor(action_reward))
    for s0 in range(n_states):
        for actions, states, prob in enumerate_paths(reward, table.numpy(), s0, horizon, action_reward):
            path_log_prob = sum(float(log_policy[t, states[t], a]) for t, a in enumerate(actions))
            assert math.exp(path_log_prob) == pytest.approx(prob, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("gamma", [0.5, 1.0])
def test_action_reward_matches_loops_and_zero_is_no_action_reward(gamma):
    rng = np.random.default_rng(11)
    table = lattice_table(4)
    reward = rng.normal(scale=2.0, size=(3, table.shape[0]))
    action_reward = rng.normal(scale=2.0, size=(3, table.shape[1]))
    log_policy = soft_value_iteration(torch.tensor(reward), table, 4, gamma, torch.tensor(action_reward))
    for row in range(3):
        expected = np.array(soft_value_iteration_loops(reward[row].tolist(), table.tolist(), 4, gamma,
                                                       action_reward[row].tolist()))
        available = ~np.isneginf(expected)
        np.testing.assert_array_equal(np.isneginf(log_policy[row].numpy()), ~available)
        np.testing.assert_allclose(log_policy[row].numpy()[available], expected[available], rtol=1e-10, atol=1e-12)
    zero = soft_value_iteration(torch.tensor(reward), table, 4, gamma, torch.zeros(3, table.shape[1], dtype=DOUBLE))
    torch.testing.assert_close(zero, soft_value_iteration(torch.tensor(reward), table, 4, gamma))


def test_action_reward_gradient_is_expected_minus_demonstrated_counts():
    """At gamma = 1, d/dr of the path NLL = expected minus demonstrated counts of each action."""
    rng = np.random.default_rng(5)
    table = lattice_table(3)
    n_states, n_actions, horizon, s0 = table.shape[0], table.shape[1], 3, 4
    reward = torch.tensor(rng.normal(size=n_states))
    action_reward = torch.tensor(rng.normal(size=n_actions), requires_grad=True)
    actions = [1, 3, 5]
    states = [s0]
    for a in actions:
        states.append(int(table[states[-1], a]))
    assert min(states) >= 0
    log_policy = soft_value_iteration(reward, table, horizon, 1.0, action_reward)
    nll = -sum(log_policy[t, states[t], a] for t, a in enumerate(actions))
    (action_gradient,) = torch.autograd.grad(nll, (action_reward,))
    expected_actions = torch.zeros(n_actions, dtype=DOUBLE)
    for path_actions, _, prob in enumerate_paths(reward.numpy(), table.numpy(), s0, horizon,
                                                 action_reward.detach().numpy()):
        for a in path_actions:
            expected_actions[a] += prob
    for a in actions:
        expected_actions[a] -= 1.0
    torch.testing.assert_close(action_gradient, expected_actions, rtol=1e-9, atol=1e-12)


def test_action_reward_gradcheck_and_shape_error():
    table = random_table(np.random.default_rng(8), 5, 3)
    start = torch.full((5,), 0.2, dtype=DOUBLE)
    weights = torch.linspace(-1.0, 1.0, 5, dtype=DOUBLE)

    def objective(reward, action_reward):
        log_policy = soft_value_iteration(reward, table, 3, 0.8, action_reward)
        return (state_visitation(log_policy, table, start) * weights).sum()

    reward = torch.tensor(np.random.default_rng(9).normal(size=(2, 5)), requires_grad=True)
    action_reward = torch.tensor(np.random.default_rng(10).normal(size=(2, 3)), requires_grad=True)
    assert torch.autograd.gradcheck(objective, (reward, action_reward))
    with pytest.raises(ValueError, match="action_reward must have shape"):
        soft_value_iteration(reward.detach(), table, 3, 0.8, torch.zeros(2, 4, dtype=DOUBLE))


def test_sample_paths_action_frequencies_match_the_policy_chi_square():
    """Inverse-CDF draw: per (step, state), the drawn actions follow pi_t(. | s) (Pearson chi-square
    below its 1e-4 quantile), and an action of probability zero, first, last or between, is never drawn."""
    table = lattice_table(3)  # 9 states, 9 actions; the centre (4) has every move
    probs = torch.tensor([[0.0, 0.1, 0.0, 0.3, 0.05, 0.05, 0.2, 0.3, 0.0],
                          [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]], dtype=torch.float64)
    log_policy = torch.full((2, 1, 9, 9), -math.inf, dtype=torch.float64)
    log_policy[0, 0, 4], log_policy[1, 0, 4] = probs.log()
    n = 40000
    paths = sample_paths(log_policy, table, torch.tensor([4, 4]), n, torch.Generator().manual_seed(3))
    for b in range(2):
        counts = torch.stack([(paths[b, :, 1] == table[4, a]).sum() for a in range(9)]).double()
        assert (counts[probs[b] == 0] == 0).all()
        expected = n * probs[b][probs[b] > 0]
        statistic = float((((counts[probs[b] > 0] - expected) ** 2) / expected).sum())
        assert statistic < chi2.ppf(1 - 1e-4, df=len(expected) - 1), (b, counts)


def test_sample_paths_deterministic_per_generator():
    """Same generator seed, same paths; another seed, other paths."""
    table = lattice_table(4)
    rewards = torch.tensor(np.random.default_rng(2).normal(size=(3, 16)), dtype=torch.float32)
    log_policy = soft_value_iteration(rewards, table, 4, 1.0)
    start = torch.tensor([5, 6, 9])
    first = sample_paths(log_policy, table, start, 50, torch.Generator().manual_seed(7))
    assert torch.equal(first, sample_paths(log_policy, table, start, 50, torch.Generator().manual_seed(7)))
    assert not torch.equal(first, sample_paths(log_policy, table, start, 50, torch.Generator().manual_seed(8)))
