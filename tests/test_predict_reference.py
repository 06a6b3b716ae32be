"""The forecast against its plain reference (medirl.predict_reference): the same draws, the same numbers."""

import numpy as np
import pytest
import torch

from factories import random_walkers
from medirl.features import channel_names
from medirl.lattice import build_lattice
from medirl.mdp import rollout_thresholds, sample_paths, soft_value_iteration
from medirl.predict import forecast
from medirl.predict_reference import counting_sample_paths, reference_baseline_forecast, reference_forecast
from medirl.scoring import baseline_forecast
from medirl.study import BASELINES
from medirl.train import build_model
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SETTINGS = {"state_dims": ["x", "y"], "hidden_sizes": [32], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
            "forward_moves": 2, "side_moves": 1, "action_reward": True, "n_samples": 6, "oversample": 120,
            "kde_samples": 150, "reduction": "kmeans"}


def test_the_rollouts_are_the_counting_sampler_s_for_the_same_uniforms():
    variant = resolve_variant(SETTINGS, {}, "test")
    lattice = build_lattice(variant.lattice)
    rewards = torch.tensor(np.random.default_rng(0).normal(size=(5, lattice.n_states)) * 3, dtype=torch.float32)
    log_policy = soft_value_iteration(rewards, lattice.next_state, 12, 1.0)
    start = torch.full((5,), lattice.start_index)
    thresholds = rollout_thresholds(12, 5 * 300, torch.Generator().manual_seed(2))
    fast = sample_paths(log_policy, lattice.next_state, start, 300, thresholds=thresholds)
    assert torch.equal(fast, counting_sample_paths(log_policy, lattice.next_state, start, 300, thresholds))
    assert torch.equal(fast, sample_paths(log_policy, lattice.next_state, start, 300, torch.Generator().manual_seed(2)))
    with pytest.raises(ValueError, match="thresholds of shape"):
        sample_paths(log_policy, lattice.next_state, start, 300, thresholds=thresholds[:, :-1])


@pytest.mark.parametrize("overrides", [{"timing": "median", "cv_blend": 0.3}, {"timing": "expected_moves"},
                                       {"timing": "median", "reduction": "none"}])
def test_the_forecast_is_its_plain_reference(overrides):
    """Deterministic forecasts to rounding (the sums over counted states), the draws exactly, the
    clusters to rounding, the KDE-NLL to its float32 sums."""
    variant = resolve_variant(SETTINGS, overrides, "test")
    lattice = build_lattice(variant.lattice)
    net = build_model(variant, len(channel_names(variant.features)), lattice, seed=0).eval()
    windows = random_walkers(9, seed=4)
    fast = forecast(net, variant, lattice, windows, seed=5, device=CPU)
    plain = reference_forecast(net, variant, lattice, windows, seed=5)
    np.testing.assert_allclose(fast.mean, plain.mean, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.raw_samples, plain.raw_samples)
    np.testing.assert_allclose(fast.samples, plain.samples, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.kde_nll, plain.kde_nll, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(fast.move_accuracy, plain.move_accuracy)


def test_a_stochastic_baseline_is_its_plain_reference():
    train, test = random_walkers(40, seed=1), random_walkers(30, seed=2)
    sampler = {"n_samples": 5, "draws": 80, "reduction": "kmeans", "kde_samples": 100}
    fast, _ = baseline_forecast(BASELINES["cv_sampled"], train, test, sampler, seed=3)
    plain = reference_baseline_forecast(BASELINES["cv_sampled"], train, test, sampler, seed=3)
    np.testing.assert_array_equal(fast.mean, plain.mean)
    np.testing.assert_array_equal(fast.raw_samples, plain.raw_samples)
    np.testing.assert_allclose(fast.samples, plain.samples, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.kde_nll, plain.kde_nll)
