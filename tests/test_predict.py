"""Forecasting from the learned reward (medirl.predict)."""

import numpy as np
import pytest
import torch

from factories import make_windows, random_walkers, run_key, walker
from medirl.baselines import constant_velocity
from medirl.lattice import build_lattice
from medirl.model import build_reward_net
from medirl.predict import WEISZFELD_ITERATIONS, forecast, geometric_median, retime, state_counts
from medirl.settings import TIMINGS, PredictConfig
from medirl.train import train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SMALL = {"state_dims": ["x", "y"], "hidden_sizes": [32], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
         "batch_size": 16}
LAT = build_lattice(resolve_variant(SMALL, {}, "test").lattice)
"""The lattice of every SMALL variant (they differ in other settings): a run builds its lattice once."""


def untrained(variant, n_channels):
    torch.manual_seed(0)
    return build_reward_net(variant.model, n_channels, build_lattice(variant.lattice).coords).eval()


def test_shapes_and_seeded_samples():
    v = resolve_variant(SMALL, {"n_samples": 5}, "test")
    windows = random_walkers(7, seed=0)
    net = untrained(v, 31)
    a = forecast(net, v, LAT, windows, seed=1, device=CPU)
    b = forecast(net, v, LAT, windows, seed=1, device=CPU)
    c = forecast(net, v, LAT, windows, seed=2, device=CPU)
    assert a.mean.shape == (7, 12, 2) and a.samples.shape == (7, 5, 12, 2) and a.move_accuracy.shape == (7,)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)
    np.testing.assert_array_equal(a.mean, c.mean)  # the deterministic forecast does not depend on the seed
    assert ((a.move_accuracy >= 0) & (a.move_accuracy <= 1)).all()


def test_straight_walkers_after_training_follow_constant_velocity():
    v = resolve_variant(SMALL, {"epochs": 15, "learning_rate": 0.01, "patience": 15}, "test")
    rng = np.random.default_rng(0)
    tracks = [walker(speed=rng.uniform(0.8, 1.5), heading=rng.uniform(-np.pi, np.pi), start=rng.uniform(-5, 5, 2))
              for _ in range(80)]
    windows = make_windows(tracks)
    model = train_variant(windows.take(range(64)), windows.take(range(64, 80)), v, run_key(0), device=CPU,
                          progress=lambda m: None).model
    test = make_windows([walker(speed=1.1, heading=0.7, start=(1.0, 2.0)), walker(speed=0.9, heading=-2.0)])
    f = forecast(model.net, model.variant, model.lattice, test, seed=0, device=CPU)
    cv = test.fut[..., :2]  # these walkers are exactly constant velocity
    ade = np.linalg.norm(f.mean - cv, axis=-1).mean()
    assert ade < 0.1, ade
    assert f.move_accuracy.min() == pytest.approx(1.0)


class FixedReward(torch.nn.Module):
    """A stand-in reward network returning one fixed reward map for every window."""

    def __init__(self, reward):
        super().__init__()
        self.reward = torch.as_tensor(reward, dtype=torch.float32)

    def forward(self, features):
        return self.reward.expand(len(features), -1)

    def rewards(self, features):
        return self.forward(features), None


def test_retime_walks_the_arc_length_of_a_hand_built_curve():
    # L-shaped path (0,0) -> (3,0) -> (3,4), with a repeated vertex (a "stay") at the end.
    curve = np.array([[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [3.0, 4.0]]])
    arc = np.array([[0.0, 1.0, 3.0, 5.0, 7.0, 9.0]])
    expected = [[0, 0], [1, 0], [3, 0], [3, 2], [3, 4], [3, 6]]  # beyond the end: along the last real segment
    np.testing.assert_allclose(retime(curve, arc)[0], expected, atol=1e-12)
    # A path of zero length is extrapolated along the heading (+x).
    np.testing.assert_allclose(retime(np.zeros((1, 3, 2)), np.array([[0.5, 2.0]]))[0], [[0.5, 0], [2.0, 0]])
    with pytest.raises(ValueError, match="arc lengths"):
        retime(curve, -arc)


def test_timing_is_validated():
    assert PredictConfig().timing == "expected_moves"
    with pytest.raises(ValueError, match="chk.timing"):
        resolve_variant(SMALL, {"timing": "fastest"}, "chk")


@pytest.mark.parametrize("timing", TIMINGS)
def test_a_forward_reward_forecasts_constant_velocity_under_every_timing(timing):
    v = resolve_variant(SMALL, {"timing": timing}, "test")
    coords = build_lattice(v.lattice).coords
    net = FixedReward(20.0 * coords[:, 0] - 20.0 * np.abs(coords[:, 1]))  # forward moves only, in effect
    test = make_windows([walker(speed=1.1, heading=0.7, start=(1.0, 2.0)), walker(speed=0.6, heading=-2.0)])
    f = forecast(net, v, LAT, test, seed=0, device=CPU)
    np.testing.assert_allclose(f.mean, test.fut[..., :2], atol=1e-3)


def test_expected_moves_timing_slows_down_where_the_policy_stays():
    v = resolve_variant(SMALL, {}, "test")
    coords = build_lattice(v.lattice).coords
    net = FixedReward(np.where((coords == 0).all(axis=1), 0.0, -8.0))  # staying at the origin is best
    test = make_windows([walker(speed=1.0, heading=0.3)])
    moves = forecast(net, v, LAT, test, seed=0, device=CPU).mean
    origin = test.obs[:, -1, :2]
    step = np.linalg.norm(test.obs[0, -1, :2] - test.obs[0, -2, :2])
    # Walked at the observed speed the 12 steps would end 12 steps out; expected_moves nearly stops.
    assert np.linalg.norm(moves[0, -1] - origin[0]) < 0.2 * step


def test_deterministic_forecast_is_reproducible():
    v = resolve_variant(SMALL, {"n_samples": 3}, "test")
    windows = random_walkers(5, seed=3)
    net = untrained(v, 31)
    a, b = (forecast(net, v, LAT, windows, seed=s, device=CPU) for s in (0, 0))
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.samples, b.samples)
    # The re-timed forecast starts next to the last observed position, at most one observed step away.
    step = np.linalg.norm(windows.obs[:, -1, :2] - windows.obs[:, -2, :2], axis=-1)
    assert (np.linalg.norm(a.mean[:, 0] - windows.obs[:, -1, :2], axis=-1) <= step + 1e-9).all()


def _median_of(points: np.ndarray) -> np.ndarray:
    """:func:`medirl.predict.geometric_median` of ``(N, M, T, 2)`` points, handed over as lattice
    states (every distinct point a state of its own)."""
    table, states = np.unique(points.reshape(-1, 2), axis=0, return_inverse=True)
    counts = state_counts(torch.from_numpy(states.reshape(points.shape[:-1])), len(table))
    return geometric_median(counts, torch.from_numpy(table))


def test_geometric_median_is_the_l1_optimal_point():
    # Collinear points: the geometric median is the ordinary median, however far the outlier.
    points = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [100.0, 0.0]]])[:, :, None]
    np.testing.assert_allclose(_median_of(points), [[[2.0, 0.0]]], atol=0.05)
    # Four corners of a square: the centre; batched over the time axis as in predict.
    square = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]])
    batch = np.stack([square, square + 5.0], axis=1)[None]  # (1, M=4, T=2, 2)
    np.testing.assert_allclose(_median_of(batch), [[[1.0, 1.0], [6.0, 6.0]]], atol=1e-6)
    rng = np.random.default_rng(0)
    cloud = (rng.normal(size=(1, 200, 1, 2)) * [3.0, 1.0])
    median = _median_of(cloud)[0, 0]
    total = lambda y: np.linalg.norm(cloud[0, :, 0] - y, axis=-1).sum()
    for shift in ([0.05, 0], [0, 0.05], [-0.05, 0], [0, -0.05]):
        assert total(median) <= total(median + np.array(shift))


def test_geometric_median_over_visited_states_is_weiszfeld_over_every_rollout():
    """The sums over the distinct states, weighted by their counts, are the sums over the rollouts."""
    rng = np.random.default_rng(3)
    coords = rng.normal(size=(9, 2))
    states = rng.integers(0, 9, size=(3, 40, 4))  # 40 rollouts over 9 states: many repeats
    states[1, :, 2] = 5  # every rollout in one state: the median is that state
    points = coords[states]  # (N, M, H, 2)
    median = points.mean(axis=1)
    for _ in range(WEISZFELD_ITERATIONS):  # the textbook iteration over all M points
        weight = 1.0 / np.maximum(np.linalg.norm(points - median[:, None], axis=-1), 1e-9)
        median = (points * weight[..., None]).sum(axis=1) / weight.sum(axis=1)[..., None]
    got = geometric_median(state_counts(torch.from_numpy(states), 9), torch.from_numpy(coords))
    np.testing.assert_allclose(got, median, atol=1e-12)
    np.testing.assert_allclose(got[1, 2], coords[5], atol=1e-9)


def test_cv_blend_mixes_the_deterministic_forecast_with_constant_velocity_only():
    windows = random_walkers(5, seed=11)
    settings = {"n_samples": 10, "oversample": 40, "reduction": "kmeans", "timing": "median"}
    base = resolve_variant(SMALL, settings, "test")
    net = FixedReward(np.random.default_rng(2).normal(size=LAT.n_states))
    policy = forecast(net, base, LAT, windows, seed=4, device=CPU)
    cv = constant_velocity(windows.obs)
    assert np.abs(policy.mean - cv).max() > 0.05  # the random reward does not forecast CV by itself
    blends = {w: forecast(net, resolve_variant(SMALL, {**settings, "cv_blend": w}, "test"), LAT, windows, seed=4,
                          device=CPU) for w in (0.0, 0.25, 1.0)}
    np.testing.assert_array_equal(blends[0.0].mean, policy.mean)
    np.testing.assert_allclose(blends[1.0].mean, cv, atol=1e-12)  # exactly the cv baseline
    np.testing.assert_allclose(blends[0.25].mean, 0.75 * policy.mean + 0.25 * cv, atol=1e-12)
    for blended in blends.values():
        # The draws are untouched; the reduced set's deterministic member is the blend.
        np.testing.assert_array_equal(blended.raw_samples, policy.raw_samples)
        np.testing.assert_array_equal(blended.kde_nll, policy.kde_nll)
        np.testing.assert_allclose(blended.samples[:, 0], blended.mean, atol=1e-12)
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="cv_blend"):
            resolve_variant(SMALL, {"cv_blend": bad}, "test")


@pytest.mark.parametrize("timing", ["median", "expected_moves"])
def test_the_forecast_does_not_depend_on_how_many_windows_go_through_together(monkeypatch, timing):
    """The uniforms are drawn per chunk and handed to each block: blocks of 2 and of a whole chunk
    give the same draws and so the same forecasts (to the float32 rounding of the network's batched
    forward pass, which may depend on the batch); a different chunk size draws differently."""
    import medirl.predict as predict
    v = resolve_variant(SMALL, {"n_samples": 5, "oversample": 30, "kde_samples": 40, "timing": timing}, "test")
    windows = random_walkers(7, seed=5)
    net = untrained(v, 31)
    whole = forecast(net, v, LAT, windows, seed=3, device=CPU)
    monkeypatch.setattr(predict, "BLOCK", 2)
    blocks = forecast(net, v, LAT, windows, seed=3, device=CPU)
    for field in ("mean", "samples", "raw_samples", "kde_nll", "move_accuracy"):
        np.testing.assert_allclose(getattr(blocks, field), getattr(whole, field), rtol=0, atol=1e-5)
    monkeypatch.setattr(predict, "CHUNK", 4)
    assert not np.array_equal(forecast(net, v, LAT, windows, seed=3, device=CPU).raw_samples, whole.raw_samples)
