"""The lattice MDP: states and masked moves, window geometry, expert projection (medirl.lattice)."""

import numpy as np
import pytest

from factories import make_windows, random_walkers, walker
from medirl.lattice import ACTIONS, HORIZON, build_lattice, expert_states, window_geometry
from medirl.settings import LatticeConfig

LAT = LatticeConfig(cells_forward=12, cells_back=2, cells_side=4, min_cell_size=0.1)


def test_lattice_size_start_and_border_masking():
    lat = build_lattice(LAT)
    assert lat.n_states == 15 * 9 and lat.next_state.shape == (lat.n_states, 9)
    assert tuple(lat.coords[lat.start_index]) == (0, 0)
    ns = lat.next_state.numpy()
    for s, (i, j) in enumerate(lat.coords):
        for a, (di, dj) in enumerate(ACTIONS):
            inside = -2 <= i + di <= 12 and -4 <= j + dj <= 4
            assert (ns[s, a] >= 0) == inside
            if inside:
                assert tuple(lat.coords[ns[s, a]]) == (i + di, j + dj)
    assert (ns[:, 0] == np.arange(lat.n_states)).all()  # stay is always available


def test_geometry_heading_cell_size_and_round_trip():
    w = make_windows([walker(speed=1.0, heading=np.pi / 2), walker(speed=0.05, heading=np.pi)])
    geo = window_geometry(w, LAT)
    np.testing.assert_allclose(geo.cell_size, [0.4, 0.1])  # speed × dt, then the clamp
    np.testing.assert_allclose(geo.rotation[0][:, 0], [0, 1], atol=1e-12)  # +x along the heading (north)
    np.testing.assert_allclose(geo.rotation[0][:, 1], [-1, 0], atol=1e-12)  # +y to its left
    np.testing.assert_allclose(geo.origin, w.obs[:, -1, :2])
    cells = np.random.default_rng(0).normal(size=(2, 5, 2)) * 3
    np.testing.assert_allclose(geo.to_cells(geo.to_world(cells)), cells, atol=1e-12)
    # Constant velocity is exactly one forward cell per step.
    np.testing.assert_allclose(geo.to_cells(w.fut[:, :, :2])[0], np.stack([np.arange(1, 13), np.zeros(12)], 1),
                               atol=1e-9)
    with pytest.raises(ValueError, match="expected shape"):
        geo.to_cells(w.fut[:1, :, :2])


def test_heading_falls_back_when_standing_still():
    track = walker(speed=1.0, heading=np.pi / 2)
    track[7] = track[6]  # stood still in the last step
    geo = window_geometry(make_windows([track]), LAT)
    np.testing.assert_allclose(geo.rotation[0][:, 0], [0, 1], atol=1e-12)
    assert geo.cell_size[0] == LAT.min_cell_size


def test_expert_projection_straight_and_turning():
    lat = build_lattice(LatticeConfig(cells_forward=12, cells_back=2, cells_side=12))
    straight = make_windows([walker(speed=1.2)])
    states, actions = expert_states(straight, lat, window_geometry(straight, lat.config))
    assert states.shape == (1, HORIZON + 1) and actions.shape == (1, HORIZON)
    assert (actions == 1).all() and [tuple(lat.coords[s]) for s in states[0]] == [(t, 0) for t in range(13)]
    # Left turn starting at the first future step: the projected path drifts to +y.
    track = walker(speed=1.2)
    track[8:] = track[7] + np.cumsum(1.2 * 0.4 * np.stack([np.cos(0.15 * np.arange(1, 13)),
                                                             np.sin(0.15 * np.arange(1, 13))], 1), 0)
    turning = make_windows([track])
    geo = window_geometry(turning, lat.config)
    states, actions = expert_states(turning, lat, geo)
    cells = lat.coords[states[0]]
    truth = geo.to_cells(turning.fut[:, :, :2])[0]
    assert cells[-1, 1] >= 8 and (np.diff(cells[:, 1]) >= 0).all()
    # Greedy projection stays within about one cell of the truth.
    assert np.abs(cells[1:] - truth).max() <= 1.0
    # Each recorded action leads from state t to state t+1.
    ns = lat.next_state.numpy()
    assert (ns[states[0, :-1], actions[0]] == states[0, 1:]).all()


def test_expert_stops_at_the_border():
    lat = build_lattice(LatticeConfig(cells_forward=5, cells_back=1, cells_side=1))
    w = make_windows([walker(speed=1.0)])
    states, _ = expert_states(w, lat, window_geometry(w, lat.config))
    assert [lat.coords[s][0] for s in states[0]] == [0, 1, 2, 3, 4, 5] + [5] * 7


def test_geometry_take_and_window_chunks_line_up():
    w = random_walkers(5, seed=2)
    geo = window_geometry(w, LAT)
    chunks = list(w.chunks(2))
    assert [(rows.start, rows.stop, len(part)) for rows, part in chunks] == [(0, 2, 2), (2, 4, 2), (4, 5, 1)]
    for rows, part in chunks:
        np.testing.assert_array_equal(part.obs, w.obs[rows])
        sub = geo.take(rows)
        assert len(sub) == len(part)
        # The geometry of a part is the part's own geometry.
        own = window_geometry(part, LAT)
        for field in ("origin", "rotation", "cell_size"):
            np.testing.assert_array_equal(getattr(sub, field), getattr(own, field))
    with pytest.raises(ValueError, match="size must be >= 1"):
        next(w.chunks(0))



def test_speed_lattice_moves_transitions_and_maxent_paths_by_enumeration():
    """Several step lengths (forward_moves, side_moves): the move set, its transitions, and the
    MaxEnt path distribution with move rewards against brute-force enumeration (gamma = 1)."""
    import itertools
    import math

    import torch

    from medirl.lattice import lattice_actions
    from medirl.mdp import soft_value_iteration, state_distribution_per_step
    from medirl.settings import LatticeConfig

    cfg = LatticeConfig(cells_forward=5, cells_back=1, cells_side=2, cell_scale=0.5, forward_moves=3, side_moves=2)
    moves = lattice_actions(cfg)
    assert len(moves) == 5 * 5 and len({tuple(m) for m in moves}) == 25
    np.testing.assert_array_equal(moves[:9], ACTIONS)  # the king moves keep their indices
    lattice = build_lattice(cfg)
    table = lattice.next_state.numpy()
    for s, cell in enumerate(lattice.coords):
        for a, move in enumerate(moves):
            target = lattice.index_of(cell + move)
            assert table[s, a] == target
    # Each move is a shift: distinct states go to distinct successors (predecessor gather applies).
    for a in range(len(moves)):
        successors = table[:, a][table[:, a] >= 0]
        assert len(successors) == len(set(successors))
    # SAM time: steps at the observed speed (2 cells per step at cell_scale 0.5).
    i = lattice.index_of(np.array([4, 0]))
    assert lattice.steps_to_reach[i] == 2

    rng = np.random.default_rng(0)
    reward = rng.normal(size=lattice.n_states)
    move_reward = rng.normal(size=len(moves))
    horizon = 2
    log_policy = soft_value_iteration(torch.tensor(reward), lattice.next_state, horizon, 1.0, torch.tensor(move_reward))
    start = lattice.start_index
    paths = []
    for actions in itertools.product(range(len(moves)), repeat=horizon):
        states = [start]
        for a in actions:
            states.append(int(table[states[-1], a]))
            if states[-1] < 0:
                break
        else:
            paths.append((actions, states, sum(reward[s] for s in states) + sum(move_reward[a] for a in actions)))
    z = sum(math.exp(score) for *_, score in paths)
    expected = np.zeros((horizon + 1, lattice.n_states))
    for actions, states, score in paths:
        p = math.exp(score) / z
        assert math.exp(sum(float(log_policy[t, states[t], a]) for t, a in enumerate(actions))) == pytest.approx(p)
        for t, s in enumerate(states):
            expected[t, s] += p
    one_hot = torch.zeros(lattice.n_states, dtype=torch.float64)
    one_hot[start] = 1.0
    steps = state_distribution_per_step(log_policy, lattice.next_state, one_hot)
    np.testing.assert_allclose(steps.numpy(), expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("overrides", [{}, {"cells_forward": 36, "cells_side": 10, "forward_moves": 3, "side_moves": 2},
                                       {"cells_back": 0, "cells_side": 0}])
def test_config_counts_match_the_built_lattice(overrides):
    cfg = LatticeConfig(**overrides)
    lattice = build_lattice(cfg)
    assert (lattice.n_states, len(lattice.actions)) == (cfg.n_states, cfg.n_actions)


def test_lattice_floor_is_the_best_path_by_enumeration_and_below_the_greedy_projection():
    import itertools

    from medirl.lattice import lattice_floor, projection_errors

    # A one-row lattice (cells 0..4 ahead, no side cells): stay, forward and back are the only moves,
    # so every one of the 3^12 move sequences can be enumerated.
    cfg = LatticeConfig(cells_forward=4, cells_back=0, cells_side=0)
    lattice = build_lattice(cfg)
    windows = random_walkers(4, seed=11, turn_scale=0.3)
    geometry = window_geometry(windows, cfg)
    ade, fde = lattice_floor(windows, lattice, geometry)
    moves = np.array(list(itertools.product((-1, 0, 1), repeat=HORIZON)))
    cells = np.cumsum(moves, axis=1)
    feasible = ((cells >= 0) & (cells <= 4)).all(axis=1)
    cells = cells[feasible]
    for n in range(len(windows)):
        target = geometry.take(slice(n, n + 1)).to_cells(windows.fut[n:n + 1, :, :2])[0]  # (H, 2) cells
        error = np.hypot(cells - target[None, :, 0], target[None, :, 1]) * geometry.cell_size[n]  # (paths, H)
        assert ade[n] == pytest.approx(error.mean(axis=1).min(), rel=1e-9)
        assert fde[n] == pytest.approx(error[:, -1].min(), rel=1e-9)
    # On the real lattice: never above the greedy projection that training learns, 0 for constant velocity.
    fine = LatticeConfig(cells_forward=26, cells_side=6, cell_scale=0.5, forward_moves=3, side_moves=2)
    lattice = build_lattice(fine)
    windows = random_walkers(20, seed=12, turn_scale=0.2)
    geometry = window_geometry(windows, fine)
    states, _ = expert_states(windows, lattice, geometry)
    greedy = np.linalg.norm(geometry.to_world(lattice.coords[states[:, 1:]].astype(float)) - windows.fut[..., :2], axis=-1)
    np.testing.assert_allclose(projection_errors(windows, lattice, geometry), (greedy.mean(axis=1), greedy[:, -1]))
    ade, fde = lattice_floor(windows, lattice, geometry)
    assert (ade <= greedy.mean(axis=1) + 1e-12).all() and (fde <= greedy[:, -1] + 1e-12).all()
    assert (ade < greedy.mean(axis=1) - 1e-6).any()  # the greedy projection is not always the best path
    straight = make_windows([walker(speed=1.3, heading=0.8)])
    zero = lattice_floor(straight, lattice, window_geometry(straight, fine))
    np.testing.assert_allclose(zero, 0.0, atol=1e-9)
