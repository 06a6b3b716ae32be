"""The best-of-K reduction (medirl.sampling) on hand-built draws."""

from __future__ import annotations

import numpy as np
import pytest

import torch

from medirl.lattice import Geometry
from medirl.baselines import straight_lines
from medirl.sampling import distinct_endpoints, reduce_samples, reduce_straight_lines


def _two_bundles(n_each=30):
    """Straight trajectories ending near (10, 0) or near (0, 10), with small jitter."""
    rng = np.random.default_rng(0)
    t = np.arange(1, 13)[:, None] / 12.0
    ends = np.concatenate([np.array([10.0, 0.0]) + rng.normal(0, 0.1, (n_each, 2)),
                           np.array([0.0, 10.0]) + rng.normal(0, 0.1, (n_each, 2))])
    return (t[None] * ends[:, None, :])[None]  # (1, 2 n_each, 12, 2)


def test_kmeans_finds_both_modes_and_keeps_the_deterministic_forecast_first():
    draws = _two_bundles()
    deterministic = np.zeros((1, 12, 2))
    out = reduce_samples(draws, deterministic, n_samples=3, reduction="kmeans")
    assert out.shape == (1, 3, 12, 2)
    np.testing.assert_array_equal(out[0, 0], deterministic[0])
    ends = sorted(map(tuple, np.round(out[0, 1:, -1])))
    assert ends == [(0.0, 10.0), (10.0, 0.0)]  # the two cluster means, one per mode


def test_none_reduction_keeps_the_first_draws():
    draws = _two_bundles()
    raw = reduce_samples(draws, np.zeros((1, 12, 2)), n_samples=4, reduction="none")
    np.testing.assert_array_equal(raw, draws[:, :4])


def test_reduction_is_deterministic_given_the_draws_and_checks_its_input():
    rng = np.random.default_rng(5)
    draws = rng.normal(size=(300, 40, 12, 2)).cumsum(axis=2)  # spans two REDUCE_CHUNKs
    mean = draws.mean(axis=1)
    a = reduce_samples(draws, mean, 20, "kmeans")
    np.testing.assert_array_equal(a, reduce_samples(draws, mean, 20, "kmeans"))
    assert np.isfinite(a).all()
    with pytest.raises(ValueError, match="need at least n_samples"):
        reduce_samples(draws[:, :5], mean, 20, "kmeans")
    with pytest.raises(ValueError, match="reduction must be one of"):
        reduce_samples(draws, mean, 20, "median")


def _lattice_draws(seed: int, n: int = 5, m: int = 300):
    """Lattice paths (integer cells) and the similarity map of each window into metres (rotated,
    scaled, shifted)."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(-1, 2, size=(n, m, 12, 2)) + np.array([1, 0])
    cells = steps.cumsum(axis=2).astype(np.float64)
    angle, scale, shift = rng.uniform(0, 6.3, n), rng.uniform(0.2, 0.6, n), rng.normal(0, 5, (n, 2))
    rotation = np.stack([np.stack([np.cos(angle), -np.sin(angle)], -1), np.stack([np.sin(angle), np.cos(angle)], -1)], 1)
    return cells, Geometry(origin=shift, rotation=rotation, cell_size=scale).to_world


@pytest.mark.parametrize("reduction", ["kmeans", "none"])
def test_reducing_draws_in_their_own_frame_and_mapping_the_representatives_is_the_reduction_in_metres(reduction):
    """Draws in a frame that a similarity map takes into metres (a lattice forecaster's cells, here
    jittered so that no two distances tie) give the reduction of the draws in metres, up to rounding."""
    cells, to_world = _lattice_draws(1)
    cells = cells + np.random.default_rng(7).normal(0, 0.05, cells.shape)
    world = to_world(cells)
    deterministic = world.mean(axis=1)
    plain = reduce_samples(world, deterministic, 20, reduction)
    framed = reduce_samples(torch.from_numpy(cells), deterministic, 20, reduction, to_frame=to_world)
    np.testing.assert_allclose(framed, plain, atol=1e-9)


def test_lattice_draws_are_clustered_alike_wherever_the_window_lies():
    """On integer cells the seeding's and the first assignment's distances are exact, so a tie goes to
    the lowest index whatever the window's rotation, scale and position: the same draws in two
    placements give the same representatives, mapped."""
    cells, _ = _lattice_draws(3, n=6, m=300)
    deterministic = np.zeros((6, 12, 2))
    here, there = (Geometry(origin=np.full((6, 2), shift), rotation=np.stack([np.eye(2)] * 6) if shift == 0 else
                            np.stack([[[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]] for a in np.linspace(0.3, 5, 6)]),
                            cell_size=np.full(6, size)) for shift, size in ((0.0, 1.0), (13.7, 0.37)))
    a = reduce_samples(torch.from_numpy(cells), deterministic, 20, "kmeans", to_frame=here.to_world)
    b = reduce_samples(torch.from_numpy(cells), deterministic, 20, "kmeans", to_frame=there.to_world)
    np.testing.assert_allclose(there.to_world(here.to_cells(a[:, 1:])), b[:, 1:], atol=1e-9)


def test_clustering_the_distinct_endpoints_of_lattice_draws_is_clustering_every_draw():
    """Rollouts end in few distinct states: the K-means over those, each standing for its draws,
    gives the same representatives as the K-means over every draw, bit for bit (ties included:
    integer endpoints of a symmetric lattice sit at equal distances)."""
    cells, to_world = _lattice_draws(2, n=7, m=400)
    states = torch.from_numpy((cells[:, :, -1, 0] + 20) * 64 + cells[:, :, -1, 1] + 20).long()  # an end-state label
    distinct = distinct_endpoints(states, 64 * 64)
    assert distinct.counts.shape[1] < 400 and (distinct.counts.sum(dim=1) == 400).all()
    deterministic = to_world(cells).mean(axis=1)
    every_draw = reduce_samples(torch.from_numpy(cells), deterministic, 20, "kmeans", to_frame=to_world)
    by_distinct = reduce_samples(torch.from_numpy(cells), deterministic, 20, "kmeans", to_frame=to_world,
                                 distinct=distinct)
    np.testing.assert_array_equal(by_distinct, every_draw)
    with pytest.raises(ValueError, match="distinct endpoints of"):
        reduce_samples(torch.from_numpy(cells[:, :399]), deterministic, 20, "kmeans", distinct=distinct)
    with pytest.raises(ValueError, match="integer cells"):
        reduce_samples(torch.from_numpy(cells + 0.5), deterministic, 20, "kmeans", distinct=distinct)


@pytest.mark.parametrize("reduction", ["kmeans", "none"])
def test_straight_line_draws_reduce_to_what_their_trajectories_reduce_to(reduction):
    # Constant-velocity draws far from the origin, one window standing still: clustering their endpoints
    # and drawing each cluster's straight line gives the member-mean trajectories of the whole draws.
    rng = np.random.default_rng(2)
    origin = rng.uniform(-40, 40, (40, 2))
    steps = rng.normal(0.5, 0.3, (40, 200, 2))
    steps[4] = 0.0
    deterministic = origin[:, None] + np.arange(1, 13)[None, :, None] * steps.mean(axis=1)[:, None]
    lines = reduce_straight_lines(origin, steps, deterministic, 8, reduction)
    whole = reduce_samples(straight_lines(origin, steps), deterministic, 8, reduction)
    assert lines.shape == whole.shape == (40, 8, 12, 2)
    np.testing.assert_allclose(lines, whole, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lines[4], np.broadcast_to(origin[4], (8, 12, 2)) if reduction == "none"
                               else np.concatenate([deterministic[4, None], np.broadcast_to(origin[4], (7, 12, 2))]),
                               rtol=0, atol=1e-12)
