"""Feature channels (medirl.features)."""

import dataclasses

import numpy as np
import pytest

from factories import make_windows, random_walkers, walker
from medirl.features import channel_names
from medirl.features import compute_features as compute_with_geometry
from medirl.lattice import build_lattice, window_geometry
from medirl.settings import FeatureConfig, LatticeConfig

LAT = LatticeConfig(cells_forward=12, cells_back=2, cells_side=4, min_cell_size=0.1)


def compute_features(windows, lattice, cfg, **kwargs):
    """``compute_features`` with the windows' own geometry (as train and predict pass it)."""
    return compute_with_geometry(windows, lattice, window_geometry(windows, lattice.config), cfg, **kwargs)



def test_features_ignore_the_future():
    w = random_walkers(6, seed=3, has_z=True)
    cfg = FeatureConfig(channels=("coords", "sam", "motion", "history"))  # every group, the opt-in one too
    f1, names = compute_features(w, build_lattice(LAT), cfg)
    changed = dataclasses.replace(w, fut=w.fut + np.random.default_rng(1).normal(size=w.fut.shape) * 5)
    f2, _ = compute_features(changed, build_lattice(LAT), cfg)
    assert f1.dtype == np.float32 and f1.shape == (6, build_lattice(LAT).n_states, len(names))
    np.testing.assert_array_equal(f1, f2)
    assert names == channel_names(cfg) and names[:3] == ["coords_x", "coords_y", "coords_z"]
    # ... but they do depend on the past.
    moved = dataclasses.replace(w, obs=w.obs + np.array([0.0, 0.0, 0.1]))
    assert not np.array_equal(compute_features(moved, build_lattice(LAT), cfg)[0], f1)


def test_z_requested_without_z_is_a_clear_error():
    with pytest.raises(ValueError, match="state_dims contains 'z'"):
        compute_features(random_walkers(2, seed=0), build_lattice(LAT), FeatureConfig())
    f, names = compute_features(random_walkers(2, seed=0), build_lattice(LAT), FeatureConfig(state_dims=("x", "y")))
    assert "coords_z" not in names


def test_sam_counts_a_hand_placed_neighbour():
    # Pedestrian walks +x at 1 m/s (cell 0.4 m); a neighbour stands 0.8 m ahead, 0.3 m to the left.
    ped = walker(speed=1.0, heading=0.0)
    origin = ped[7]
    neighbour = np.tile(origin + [0.8, 0.3], (20, 1))
    w = make_windows([ped], [[neighbour]])
    cfg = FeatureConfig(state_dims=("x", "y"), channels=("sam",), sam_sectors=4, sam_ring_edges=(0.5, 1.0))
    lat = build_lattice(LAT)
    f, names = compute_features(w, lat, cfg)
    at = {tuple(c): f[0, s] for s, c in enumerate(lat.coords)}
    idx = {n: k for k, n in enumerate(names)}
    # From cell (2, 0) = (0.8, 0) m the neighbour is 0.3 m to the left: inner ring, sector "left" (1).
    assert at[(2, 0)].sum() == 1 and at[(2, 0)][idx["sam_r0_s1"]] == 1
    # From the origin it is 0.85 m ahead: outer ring, sector "ahead" (0).
    assert at[(0, 0)].sum() == 1 and at[(0, 0)][idx["sam_r1_s0"]] == 1
    # From (1, 2) = (0.4, 0.8) m it is at (0.4, -0.5): 0.64 m, outer ring, sector "right" (3).
    assert at[(1, 2)][idx["sam_r1_s3"]] == 1
    # Far away nothing is counted.
    assert at[(12, 4)].sum() == 0


def test_sam_extrapolates_neighbours_to_the_arrival_time():
    ped = walker(speed=1.0, heading=0.0)
    origin = ped[7]
    # A neighbour walking with the pedestrian at the same velocity, 1.5 m to its left.
    mate = walker(speed=1.0, heading=0.0, start=ped[0] + [0.0, 1.5])
    w = make_windows([ped], [[mate]])
    cfg = FeatureConfig(state_dims=("x", "y"), channels=("sam",), sam_sectors=4, sam_ring_edges=(0.5, 2.0))
    lat = build_lattice(LAT)
    f, names = compute_features(w, lat, cfg)
    idx = names.index("sam_r0_s1")
    # When the pedestrian arrives at (t, 1) (t steps ahead), the mate is 1.5 - 0.4 = 1.1 m to its left.
    for t in range(1, 12):
        s = lat.index_of(np.array([t, 1]))
        assert f[0, s, names.index("sam_r1_s1")] == 1 and f[0, s, idx] == 0
    assert np.isfinite(origin).all()


def test_motion_channels():
    turning = walker(speed=1.0, heading=0.0, turn=0.1)
    slowing = walker(speed=1.5, heading=0.0, accel=-0.05)
    w = make_windows([turning, slowing])
    cfg = FeatureConfig(state_dims=("x", "y"), channels=("motion",))
    lat = build_lattice(LAT)
    f, names = compute_features(w, lat, cfg)
    m = {n: f[:, :, k] for k, n in enumerate(names)}
    np.testing.assert_allclose(m["motion_turn"][0], 0.1, atol=1e-6)
    assert m["motion_speed_change"][1, 0] < 0 and abs(m["motion_speed_change"][0, 0]) < 1e-5
    np.testing.assert_allclose(m["motion_speed"][0], 1.0, rtol=1e-5)
    ahead, side = lat.index_of(np.array([3, 0])), lat.index_of(np.array([0, 3]))
    assert m["motion_align"][0, ahead] == pytest.approx(1.0) and m["motion_align"][0, side] == pytest.approx(0.0)
    # The constant-turn-rate path bends left: (3, 1) is nearer to it than (3, -1).
    left, right = lat.index_of(np.array([3, 1])), lat.index_of(np.array([3, -1]))
    assert m["motion_turn_dist"][0, left] < m["motion_turn_dist"][0, right]


def _track(steps: list[tuple[float, float]]) -> np.ndarray:
    """A 20-sample track from 7 observed displacements (metres), then standing still."""
    pos = np.concatenate([np.zeros((1, 2)), np.cumsum(np.asarray(steps, dtype=float), axis=0)])
    return np.concatenate([pos, np.repeat(pos[-1:], 12, axis=0)])


def test_history_channels_hand_computed():
    # Steps of 0.2, 0.3, 0.4, 0.5 m along +x, 0.5 m along +y (a left turn), 0.5 m along +y, then 0.25 m along +x.
    fast = _track([(0.2, 0), (0.3, 0), (0.4, 0), (0.5, 0), (0, 0.5), (0, 0.5), (0.25, 0)])
    origin = fast[7]
    standing = np.tile(origin + [1.5, 0.5], (20, 1))  # 18° off the heading: ahead
    beside = np.tile(origin + [0.2, 1.0], (20, 1))  # nearer, but 79° off the heading: not ahead
    behind = np.tile(origin + [-0.5, 0.0], (20, 1))
    slow = _track([(0.05, 0)] * 7)  # 0.125 m/s: nearly stopped throughout
    w = make_windows([fast, slow], [[standing, beside, behind], []])
    lat = build_lattice(LAT)
    f, names = compute_features(w, lat, FeatureConfig(state_dims=("x", "y"), channels=("history",)))
    assert names == channel_names(FeatureConfig(channels=("history",))) and f.shape == (2, lat.n_states, 13)
    h = {n: f[:, :, k] for k, n in enumerate(names)}
    for k, ratio in enumerate([0.8, 1.2, 1.6, 2.0, 2.0, 2.0], start=1):
        np.testing.assert_allclose(h[f"history_ratio_{k}"][0], ratio, rtol=1e-6)  # |d_k| / |d_7|, every state
    np.testing.assert_allclose(h["history_min_ratio"][0], 0.8, rtol=1e-6)
    np.testing.assert_allclose(h["history_max_ratio"][0], 2.0, rtol=1e-6)
    assert (h["history_stopped"][0] == 0).all() and (h["history_stopped"][1] == 1).all()
    # Turns between steps 4->5, 5->6, 6->7: +pi/2 (left), 0, -pi/2 (right); the mean of their absolute values.
    np.testing.assert_allclose(h["history_heading_change"][0], np.pi / 3, rtol=1e-6)
    gap, gap_before = np.hypot(1.5, 0.5), np.hypot(1.75, 0.5)  # from p_7, and from p_6 = p_7 - (0.25, 0)
    np.testing.assert_allclose(h["history_gap_ahead"][0], gap, rtol=1e-6)
    np.testing.assert_allclose(h["history_closing"][0], (gap_before - gap) / 0.4, rtol=1e-5)
    # Nobody ahead (and NaN-padded neighbour slots): capped gap, no closing speed.
    np.testing.assert_allclose(h["history_gap_ahead"][1], 4.0)
    assert (h["history_closing"][1] == 0).all() and (h["history_ratio_3"][1] == 1).all()
    # Per state: forward cell i in units of the mean observed step (0.25 m cell / (2.65 m / 7)) over cells_forward.
    for i in (-2, 0, 6, 12):
        s = lat.index_of(np.array([i, 1]))
        assert h["history_mean_step_x"][0, s] == pytest.approx(i * 0.25 / (2.65 / 7) / 12, rel=1e-5)
        assert h["history_mean_step_x"][1, s] == pytest.approx(i * 0.1 / 0.05 / 12, rel=1e-5)  # 0.1 m cell clamp


def test_history_ratios_are_capped_when_the_last_step_is_nearly_still():
    track = _track([(0.5, 0)] * 6 + [(0.02, 0)])
    f, names = compute_features(make_windows([track]), build_lattice(LAT),
                                FeatureConfig(state_dims=("x", "y"), channels=("history",)))
    np.testing.assert_allclose(f[0, :, names.index("history_ratio_1")], 4.0)  # 25 clipped to RATIO_CAP
    np.testing.assert_allclose(f[0, :, names.index("history_min_ratio")], 1.0)


def test_chunked_features_equal_one_pass_and_geometry_must_match():
    w = random_walkers(7, seed=5, has_z=True)
    lat, cfg = build_lattice(LAT), FeatureConfig(channels=("coords", "sam", "motion", "history"))
    whole, names = compute_features(w, lat, cfg, chunk_size=len(w))
    chunked, _ = compute_features(w, lat, cfg, chunk_size=3)  # chunks of 3, 3, 1 with their geometry slices
    np.testing.assert_array_equal(whole, chunked)
    with pytest.raises(ValueError, match="geometry of 6 windows for 7"):
        compute_with_geometry(w, lat, window_geometry(w.take(np.arange(6)), LAT), cfg)



def _transformed(windows, geometry, matrices):
    """The windows with every position p replaced by ``o + A_n (p - o)`` (o = the last observed position)."""
    def move(xy):
        shape = xy.shape
        flat = xy[..., :2].reshape(len(xy), -1, 2) - geometry.origin[:, None, :]
        out = np.einsum("nij,nkj->nki", matrices, flat) + geometry.origin[:, None, :]
        moved = xy.copy()
        moved[..., :2] = out.reshape(*shape[:-1], 2)
        return moved

    return dataclasses.replace(windows, obs=move(windows.obs), fut=move(windows.fut), neighbours=move(windows.neighbours))


FULL = FeatureConfig(state_dims=("x", "y"), channels=("coords", "sam", "motion", "history"))
FINE = LatticeConfig(cells_forward=20, cells_side=6, cell_scale=0.5, forward_moves=3, side_moves=2)


def test_mirroring_the_world_equals_mirroring_the_agent_frame():
    from medirl.features import mirror_features
    from medirl.lattice import expert_states, mirror_path

    windows = random_walkers(12, seed=21, turn_scale=0.15)
    lattice = build_lattice(FINE)
    geometry = window_geometry(windows, FINE)
    heading = geometry.rotation[:, :, 0]
    reflection = 2 * np.einsum("ni,nj->nij", heading, heading) - np.eye(2)  # about the heading line
    flipped = _transformed(windows, geometry, reflection)
    flipped_geometry = window_geometry(flipped, FINE)
    np.testing.assert_allclose(flipped_geometry.rotation[:, :, 0], heading, atol=1e-9)
    features, _ = compute_with_geometry(windows, lattice, geometry, FULL)
    world, _ = compute_with_geometry(flipped, lattice, flipped_geometry, FULL)
    np.testing.assert_allclose(mirror_features(features, lattice, FULL), world, atol=1e-4)
    assert not np.allclose(features, world, atol=1e-2)  # the flip is no symmetry of these windows
    states, actions = expert_states(windows, lattice, geometry)
    world_states, world_actions = expert_states(flipped, lattice, flipped_geometry)
    mirrored_states, mirrored_actions = mirror_path(states, actions, lattice)
    np.testing.assert_array_equal(mirrored_states, world_states)
    np.testing.assert_array_equal(mirrored_actions, world_actions)
    np.testing.assert_array_equal(lattice.coords[mirrored_states], lattice.coords[states] * [1, -1])


def test_rotating_the_world_changes_no_agent_frame_feature_nor_the_expert_path():
    from medirl.lattice import expert_states

    windows = random_walkers(10, seed=22, turn_scale=0.15)
    lattice = build_lattice(FINE)
    geometry = window_geometry(windows, FINE)
    angle = np.random.default_rng(0).uniform(-np.pi, np.pi, size=len(windows))
    rotation = np.stack([np.stack([np.cos(angle), -np.sin(angle)], -1), np.stack([np.sin(angle), np.cos(angle)], -1)], 1)
    rotated = _transformed(windows, geometry, rotation)
    rotated_geometry = window_geometry(rotated, FINE)
    np.testing.assert_allclose(compute_with_geometry(rotated, lattice, rotated_geometry, FULL)[0],
                               compute_with_geometry(windows, lattice, geometry, FULL)[0], atol=1e-4)
    for a, b in zip(expert_states(rotated, lattice, rotated_geometry), expert_states(windows, lattice, geometry)):
        np.testing.assert_array_equal(a, b)
