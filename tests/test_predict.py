"""Forecasting from the learned reward (medirl.predict)."""

import numpy as np
import pytest
import torch

from factories import make_windows, random_walkers, walker
from medirl.features import build_lattice
from medirl.model import build_reward_net
from medirl.predict import forecast
from medirl.train import train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SMALL = {"state_dims": ["x", "y"], "hidden_sizes": [32], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
         "batch_size": 16}


def untrained(variant, n_channels):
    torch.manual_seed(0)
    return build_reward_net(variant.model, n_channels, build_lattice(variant.lattice).coords).eval()


def test_shapes_and_seeded_samples():
    v = resolve_variant(SMALL, {"n_samples": 5}, "test")
    windows = random_walkers(7, seed=0)
    net = untrained(v, 31)
    a = forecast(net, v, windows, seed=1, device=CPU)
    b = forecast(net, v, windows, seed=1, device=CPU)
    c = forecast(net, v, windows, seed=2, device=CPU)
    assert a.mean.shape == (7, 12, 2) and a.samples.shape == (7, 5, 12, 2) and a.move_accuracy.shape == (7,)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)
    np.testing.assert_array_equal(a.mean, c.mean)  # the expectation does not depend on the seed
    assert ((a.move_accuracy >= 0) & (a.move_accuracy <= 1)).all()


def test_mean_is_the_expectation_of_the_samples():
    v = resolve_variant(SMALL, {"n_samples": 4000}, "test")
    windows = random_walkers(2, seed=5)
    f = forecast(untrained(v, 31), v, windows, seed=0, device=CPU)
    np.testing.assert_allclose(f.samples.mean(axis=1), f.mean, atol=0.05)


def test_straight_walkers_after_training_follow_constant_velocity():
    v = resolve_variant(SMALL, {"epochs": 15, "learning_rate": 0.01, "patience": 15}, "test")
    rng = np.random.default_rng(0)
    tracks = [walker(speed=rng.uniform(0.8, 1.5), heading=rng.uniform(-np.pi, np.pi), start=rng.uniform(-5, 5, 2))
              for _ in range(80)]
    windows = make_windows(tracks)
    result = train_variant(windows.take(range(64)), windows.take(range(64, 80)), v, seed=0, device=CPU,
                           progress=lambda m: None)
    net = untrained(v, result.metadata["n_channels"])
    net.load_state_dict(result.state_dict)
    test = make_windows([walker(speed=1.1, heading=0.7, start=(1.0, 2.0)), walker(speed=0.9, heading=-2.0)])
    f = forecast(net, v, test, seed=0, device=CPU)
    cv = test.fut[..., :2]  # these walkers are exactly constant velocity
    ade = np.linalg.norm(f.mean - cv, axis=-1).mean()
    assert ade < 0.1, ade
    assert f.move_accuracy.min() == pytest.approx(1.0)
