"""Reward network shapes, architectures, activations and normalisation (medirl.model)."""

import numpy as np
import pytest
import torch

from medirl.lattice import build_lattice
from medirl.model import build_reward_net, pooling_matrix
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


@pytest.mark.parametrize("architecture", ["dense", "cellwise"])
def test_rewards_are_the_state_reward_and_a_move_reward_that_starts_at_zero(architecture):
    torch.manual_seed(0)
    cfg = ModelConfig(architecture=architecture, hidden_sizes=(8,), dense_pool=2, action_reward=True)
    net = build_reward_net(cfg, 4, LAT.coords, len(LAT.actions))
    features = torch.randn(5, LAT.n_states, 4)
    reward, action_reward = net.rewards(features)
    torch.testing.assert_close(reward, net(features))
    assert action_reward.shape == (5, len(LAT.actions))
    assert not action_reward.any()  # zero last layer: no move preference before training
    without_head = build_reward_net(ModelConfig(architecture=architecture, hidden_sizes=(8,)), 4, LAT.coords)
    assert without_head.rewards(features)[1] is None
    with pytest.raises(ValueError, match="n_actions"):
        build_reward_net(cfg, 4, LAT.coords)
