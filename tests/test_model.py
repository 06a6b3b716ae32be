"""Reward network shapes, architectures, activations and normalisation (medirl.model)."""

import numpy as np
import pytest
import torch

from medirl.lattice import build_lattice
from medirl.model import RewardEnsemble, build_reward_net, pooling_matrix
from medirl.settings import LatticeConfig, ModelConfig

LAT = build_lattice(LatticeConfig(cells_forward=6, cells_back=1, cells_side=2))


@pytest.mark.parametrize("architecture", ["dense", "cellwise"])
@pytest.mark.parametrize("activation", ["relu", "leaky_relu"])
def test_shapes(architecture, activation):
    torch.manual_seed(0)
    cfg = ModelConfig(architecture=architecture, hidden_sizes=(16, 8), activation=activation, dense_pool=2)
    net = build_reward_net(cfg, 5, LAT.coords)
    reward = net(torch.randn(7, LAT.n_states, 5))
    assert reward.shape == (7, LAT.n_states)
    kinds = {type(m).__name__ for m in net.modules()}
    assert ("LeakyReLU" if activation == "leaky_relu" else "ReLU") in kinds
    linear = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linear] == [16, 8, LAT.n_states if architecture == "dense" else 1]


def test_paper_width_dense():
    net = build_reward_net(ModelConfig(), 10, LAT.coords)
    linear = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    n_blocks = net.pool.shape[0]
    assert [(m.in_features, m.out_features) for m in linear] == [(n_blocks * 10, 4096), (4096, 2048),
                                                                  (2048, LAT.n_states)]


def test_no_hidden_layer_is_linear():
    net = build_reward_net(ModelConfig(hidden_sizes=()), 3, LAT.coords)
    assert [type(m).__name__ for m in net.body] == ["Linear"]


def test_cellwise_is_the_same_mlp_per_state():
    torch.manual_seed(0)
    net = build_reward_net(ModelConfig(architecture="cellwise", hidden_sizes=(8,)), 4, LAT.coords)
    f = torch.randn(2, LAT.n_states, 4)
    f[1, 3] = f[0, 0]  # same features in different states/windows -> same reward
    r = net(f)
    assert torch.allclose(r[1, 3], r[0, 0])


def test_pooling_matrix_blocks():
    pool = pooling_matrix(LAT.coords, 3).numpy()
    # i in [-1, 6] (8 values) -> 3 blocks; j in [-2, 2] (5 values) -> 2 blocks.
    assert pool.shape == (6, LAT.n_states)
    np.testing.assert_allclose(pool.sum(axis=1), 1.0, rtol=1e-6)
    assert ((pool > 0).sum(axis=0) == 1).all()  # every state in exactly one block
    np.testing.assert_array_equal(pooling_matrix(LAT.coords, 1).numpy(), np.eye(LAT.n_states))


def test_normalisation_buffers_apply_and_travel_in_state_dict():
    torch.manual_seed(0)
    net = build_reward_net(ModelConfig(hidden_sizes=(4,), dense_pool=1), 2, LAT.coords)
    mean, std = torch.tensor([10.0, -3.0]), torch.tensor([2.0, 0.0])
    net.set_normalisation(mean, std)
    f = torch.randn(3, LAT.n_states, 2) * std + mean
    assert torch.allclose(net.normalise(net.reduce(f)), (f - mean) / torch.tensor([2.0, 1.0]))
    sd = net.state_dict()
    assert torch.equal(sd["feature_mean"], mean) and sd["feature_std"][1] == 1.0


def test_wrong_feature_shape_is_an_error():
    net = build_reward_net(ModelConfig(hidden_sizes=(4,)), 3, LAT.coords)
    with pytest.raises(ValueError, match="expects"):
        net(torch.randn(1, LAT.n_states, 4))


FINE = build_lattice(LatticeConfig(cells_forward=8, cells_back=1, cells_side=2, cell_scale=0.5, forward_moves=3,
                                   side_moves=2))


def test_cv_move_distance_is_zero_on_the_move_that_repeats_the_observed_step():
    distance = FINE.cv_move_distance
    assert distance.shape == (len(FINE.actions),)
    cv = np.flatnonzero(distance == 0)
    assert cv.size == 1 and tuple(FINE.actions[cv[0]]) == (2, 0)  # 1 / cell_scale = 2 cells forward
    np.testing.assert_allclose(distance, np.hypot(FINE.actions[:, 0] - 2, FINE.actions[:, 1]))


def _fine_net(cv_prior, action_reward=True):
    torch.manual_seed(3)
    cfg = ModelConfig(architecture="cellwise", hidden_sizes=(8,), action_reward=action_reward, cv_prior=cv_prior)
    return build_reward_net(cfg, 4, FINE.coords, len(FINE.actions), FINE.cv_move_distance)


def test_a_zero_cv_prior_is_the_model_without_it_and_a_prior_changes_no_other_weight():
    plain, zero, prior = _fine_net(0.0), _fine_net(0.0), _fine_net(1.5)
    assert plain.state_dict().keys() == zero.state_dict().keys()
    assert set(prior.state_dict()) - set(plain.state_dict()) == {"cv_prior_weight", "cv_move_distance"}
    for name, value in plain.state_dict().items():
        assert torch.equal(prior.state_dict()[name], value), name
    encoded = torch.randn(5, FINE.n_states, 4)
    head = plain.action_reward_from_encoded(encoded)
    np.testing.assert_allclose(prior.action_reward_from_encoded(encoded).detach().numpy(),
                               (head - 1.5 * torch.as_tensor(FINE.cv_move_distance, dtype=torch.float32)).detach().numpy(),
                               rtol=1e-6)
    # Without a move-reward head the prior alone is the move reward.
    alone = _fine_net(2.0, action_reward=False).action_reward_from_encoded(encoded)
    np.testing.assert_allclose(alone.detach().numpy(),
                               np.broadcast_to(-2.0 * FINE.cv_move_distance, (5, len(FINE.actions))), rtol=1e-6)
    assert _fine_net(0.0, action_reward=False).action_reward_from_encoded(encoded) is None
    with pytest.raises(ValueError, match="cv_prior"):
        build_reward_net(ModelConfig(cv_prior=1.0, action_reward=True), 4, FINE.coords, len(FINE.actions))
    with pytest.raises(ValueError, match="cv_prior"):
        ModelConfig(cv_prior=-1.0)


def test_cv_prior_weight_gradient_matches_finite_differences_and_the_maxent_identity():
    from medirl.mdp import soft_value_iteration
    from medirl.settings import TrainConfig
    from medirl.train import batch_loss

    net = _fine_net(0.7).double()
    encoded = torch.randn(3, FINE.n_states, 4, dtype=torch.float64)
    rng = np.random.default_rng(1)
    # Demonstrations: random feasible 12-move paths on the lattice.
    table = FINE.next_state.numpy()
    states, actions = np.zeros((3, 13), dtype=np.int64), np.zeros((3, 12), dtype=np.int64)
    states[:, 0] = FINE.start_index
    for t in range(12):
        for n in range(3):
            options = np.flatnonzero(table[states[n, t]] >= 0)
            actions[n, t] = rng.choice(options)
            states[n, t + 1] = table[states[n, t], actions[n, t]]
    cfg = TrainConfig(gamma=1.0)
    args = (torch.from_numpy(states), torch.from_numpy(actions), FINE.next_state, FINE.start_index, cfg)
    loss = batch_loss(net, encoded, *args)
    (grad,) = torch.autograd.grad(loss, net.cv_prior_weight)
    eps = 1e-5
    with torch.no_grad():
        net.cv_prior_weight += eps
        up = batch_loss(net, encoded, *args)
        net.cv_prior_weight -= 2 * eps
        down = batch_loss(net, encoded, *args)
        net.cv_prior_weight += eps
    assert float(grad) == pytest.approx(float(up - down) / (2 * eps), rel=1e-5, abs=1e-8)
    # The MaxEnt identity (gamma = 1): dL/dw = mean_n [sum_t f(a_t) demonstrated - E_pi sum_t f(a_t)], where
    # E_pi sum_t f(a_t) = sum_t sum_s D_t(s) sum_a pi_t(a | s) f(a).
    from medirl.mdp import state_distribution_per_step

    with torch.no_grad():
        log_policy = soft_value_iteration(net.reward_from_encoded(encoded), FINE.next_state, 12, 1.0,
                                          net.action_reward_from_encoded(encoded))
        start = torch.zeros(FINE.n_states, dtype=torch.float64)
        start[FINE.start_index] = 1.0
        d = state_distribution_per_step(log_policy, FINE.next_state, start)[:, :-1]  # (N, H, S)
        f = torch.from_numpy(FINE.cv_move_distance)
        expected = (d * (log_policy.exp() * f).sum(dim=-1)).sum(dim=(1, 2))
    demonstrated = FINE.cv_move_distance[actions].sum(axis=1)
    assert float(grad) == pytest.approx(float((torch.from_numpy(demonstrated) - expected).mean()), rel=1e-6)


@pytest.mark.parametrize("architecture", ["dense", "cellwise"])
def test_an_ensemble_s_rewards_are_the_mean_of_its_members_and_it_normalises_them_alike(architecture):
    cfg = ModelConfig(architecture=architecture, hidden_sizes=(8,), dense_pool=2, action_reward=True, goal_reward=True)
    members = []
    for seed in (0, 1, 2):
        torch.manual_seed(seed)
        members.append(build_reward_net(cfg, 4, LAT.coords, len(LAT.actions)))
    ensemble = RewardEnsemble(members)
    mean, std = torch.tensor([0.5, -1.0, 2.0, 0.0]), torch.tensor([2.0, 1.0, 0.5, 3.0])
    ensemble.set_normalisation(mean, std)
    assert all(torch.equal(m.feature_mean, mean) and torch.equal(m.feature_std, std) for m in members)
    features = torch.randn(5, LAT.n_states, 4)
    for member in members:  # goal heads start at zero: give them weights to average
        torch.nn.init.normal_(member.goal_head[-1].weight)
    reward, action_reward, terminal_reward = ensemble.rewards(features)
    parts = [m.rewards(features) for m in members]
    for averaged, k in ((reward, 0), (action_reward, 1), (terminal_reward, 2)):
        torch.testing.assert_close(averaged, (parts[0][k] + parts[1][k] + parts[2][k]) / 3)
    assert terminal_reward.shape == reward.shape
    torch.testing.assert_close(ensemble(features), reward)
    assert not torch.equal(parts[0][0], parts[1][0])  # members from different seeds differ
    assert sorted({k.split(".")[1] for k in ensemble.state_dict()}) == ["0", "1", "2"]
    without_head = RewardEnsemble([build_reward_net(ModelConfig(hidden_sizes=(8,)), 4, LAT.coords) for _ in range(2)])
    assert without_head.rewards(features)[1:] == (None, None)
    with pytest.raises(ValueError, match="at least two members"):
        RewardEnsemble(members[:1])
