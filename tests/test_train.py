"""MaxEnt / mse training, determinism, early stopping and checkpoints (medirl.train)."""

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
import torch

from factories import random_walkers, run_key
from medirl.layout import LOSSES_CSV, MODEL_JSON, MODEL_PT
from medirl.lattice import HORIZON, build_lattice, expert_states, window_geometry
from medirl.mdp import soft_value_iteration, state_visitation
from medirl.record import LOSS_COLUMNS, read_record
from medirl.features import compute_features
from medirl.model import RewardEnsemble, RewardNet
from medirl.predict import forecast
from medirl.train import batch_loss, build_model, load_checkpoint, member_seeds, save_run, train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SMALL = {"state_dims": ["x", "y"], "hidden_sizes": [32, 16], "cells_forward": 12, "cells_back": 1, "cells_side": 3,
         "epochs": 3, "patience": 3, "batch_size": 16, "learning_rate": 0.003}


@pytest.fixture(scope="module")
def data():
    return random_walkers(64, seed=0), random_walkers(16, seed=1)


def quiet(_msg):
    pass


def test_same_seed_same_history_and_weights(data):
    v = resolve_variant(SMALL, {}, "test")
    a = train_variant(*data, v, run_key(3), device=CPU, progress=quiet)
    b = train_variant(*data, v, run_key(3), device=CPU, progress=quiet)
    weights = a.model.state_dict()
    assert a.history == b.history
    assert all(torch.equal(weights[k], t) for k, t in b.model.state_dict().items())
    c = train_variant(*data, v, run_key(4), device=CPU, progress=quiet)
    assert c.history != a.history
    # A model job trains its seeds one after another in one process: an earlier run
    # (and anything else that moved the global generators) must not change a later one.
    torch.rand(5), np.random.rand(5)
    d = train_variant(*data, v, run_key(3), device=CPU, progress=quiet)
    assert d.history == a.history and all(torch.equal(weights[k], t) for k, t in d.model.state_dict().items())
    assert [row["epoch"] for row in a.history] == [1, 2, 3]


def test_forecast_settings_do_not_change_training(data):
    """Every PredictConfig field acts after training: a variant that differs only there trains the
    same network, which is what lets `python -m medirl forecast --set` score such a candidate from a
    kept model. Early stopping is on, so the validation loss (and the epoch it keeps) is compared too."""
    base = {**SMALL, "timing": "median", "oversample": 40, "reduction": "kmeans"}
    v = resolve_variant(base, {}, "test")
    forecast_only = {"timing": "expected_arc", "oversample": 80, "reduction": "farthest", "temperature": 0.7,
                     "sample_temperature": 1.5, "cv_blend": 0.5, "n_samples": 10, "kde_samples": 50}
    assert set(forecast_only) == {f.name for f in dataclasses.fields(v.predict)}
    w = resolve_variant(base, forecast_only, "test")
    a = train_variant(*data, v, run_key(5), device=CPU, progress=quiet)
    b = train_variant(*data, w, run_key(5), device=CPU, progress=quiet)
    assert a.history == b.history and a.model.record.state_dict_sha256 == b.model.record.state_dict_sha256


@pytest.mark.parametrize("loss", ["maxent", "mse"])
def test_loss_decreases(data, loss):
    v = resolve_variant(SMALL, {"loss": loss, "epochs": 4}, "test")
    lines = []
    result = train_variant(*data, v, run_key(0), device=CPU, progress=lines.append)
    train_losses = [row["train_loss"] for row in result.history]
    assert train_losses[-1] < train_losses[0]
    assert result.history[-1]["val_loss"] < result.history[0]["val_loss"]
    assert len(lines) == 4 and lines[0].startswith("epoch 1/4")


def test_maxent_gradient_is_expected_minus_demonstrated_visitation(data):
    """At gamma = 1, d(-log P(path))/dR = E[mu] - mu_D (Wulfmeier 2015, Eq. 8)."""
    train, _ = data
    v = resolve_variant(SMALL, {"gamma": 1.0}, "test")
    lattice = build_lattice(v.lattice)
    states, actions = (torch.from_numpy(a) for a in expert_states(train, lattice, window_geometry(train, v.lattice)))
    reward = torch.randn(len(train), lattice.n_states, dtype=torch.float64, requires_grad=True)

    class Fixed(torch.nn.Module):  # a "network" whose reward is the leaf tensor itself
        def reward_from_encoded(self, encoded):
            return reward

        def action_reward_from_encoded(self, encoded):
            return None

        def terminal_reward_from_encoded(self, encoded):
            return None

    loss = batch_loss(Fixed(), None, states, actions, lattice.next_state, lattice.start_index, v.train)
    (grad,) = torch.autograd.grad(loss, reward)
    start = torch.zeros(lattice.n_states, dtype=torch.float64)
    start[lattice.start_index] = 1
    with torch.no_grad():
        log_policy = soft_value_iteration(reward, lattice.next_state, HORIZON, 1.0)
        expected = state_visitation(log_policy, lattice.next_state, start)
    demonstrated = torch.zeros_like(expected).scatter_add_(1, states, torch.ones_like(states, dtype=expected.dtype))
    torch.testing.assert_close(grad * len(train), expected - demonstrated)


def test_early_stopping_restores_best(data):
    # A large learning rate makes the validation loss rise quickly; patience 1 stops there.
    v = resolve_variant(SMALL, {"epochs": 8, "patience": 1, "learning_rate": 0.3}, "test")
    result = train_variant(*data, v, run_key(0), device=CPU, progress=quiet)
    vals = [row["val_loss"] for row in result.history]
    best = int(np.argmin(vals)) + 1
    assert result.model.record.best_epoch == best
    assert result.model.record.epochs_run == len(vals) == min(best + 1, 8)
    # The model carries the kept (best) weights, not the last epoch's.
    assert result.model.record.best_loss == min(vals) and not result.model.net.training


def test_without_early_stopping_every_epoch_runs_and_the_last_weights_are_kept(data):
    # The same rising validation loss as above: without early stopping nothing stops or rewinds.
    stopped = resolve_variant(SMALL, {"epochs": 4, "patience": 1, "learning_rate": 0.3}, "test")
    fixed = resolve_variant(SMALL, {"epochs": 4, "patience": 1, "learning_rate": 0.3, "early_stopping": False}, "test")
    result = train_variant(*data, fixed, run_key(0), device=CPU, progress=quiet)
    vals = [row["val_loss"] for row in result.history]
    assert result.model.record.epochs_run == len(vals) == 4 and result.model.record.best_epoch == 4
    assert result.model.record.best_loss == vals[-1] > min(vals)  # the rise the early-stopped run stops at
    # the same seed and epochs: the same training as the early-stopped run up to its stop
    early = train_variant(*data, stopped, run_key(0), device=CPU, progress=quiet)
    assert early.history == result.history[:len(early.history)] and len(early.history) < 4
    # the kept weights are the fourth epoch's: one more epoch from the third's gives them
    three = train_variant(*data, resolve_variant(SMALL, {"epochs": 3, "learning_rate": 0.3, "early_stopping": False},
                                                 "test"), run_key(0), device=CPU, progress=quiet)
    assert three.history == result.history[:3]
    assert not all(torch.equal(three.model.net.state_dict()[k], t) for k, t in result.model.net.state_dict().items())


def test_run_files_round_trip_weights_only(tmp_path, data):
    v = resolve_variant(SMALL, {"epochs": 1}, "test")
    result = train_variant(*data, v, run_key(0), device=CPU, progress=quiet)
    folder = tmp_path / "m"
    record = save_run(result, folder, keep_weights=True, n_test=7, forecast_seconds=0.25)
    assert sorted(p.name for p in folder.iterdir()) == sorted([LOSSES_CSV, MODEL_JSON, MODEL_PT])  # no temp files
    assert record == read_record(folder / MODEL_JSON)
    assert record.run == run_key(0) and record.epochs_run == 1 and record.n_states == build_lattice(v.lattice).n_states
    assert record.n_test == 7 and record.forecast_seconds == 0.25 and record.train_seconds > 0
    assert result.model.record.n_test is None  # the trained model's own record is not changed by saving
    losses = pd.read_csv(folder / LOSSES_CSV)
    assert tuple(losses.columns) == LOSS_COLUMNS and losses.to_dict("records") == list(result.history)
    torch.load(folder / MODEL_PT, weights_only=True)  # loadable with the safe unpickler
    model = load_checkpoint(folder / MODEL_PT, folder / MODEL_JSON, CPU)
    assert model.variant == v and model.record == record and not model.net.training
    assert model.lattice.n_states == result.model.lattice.n_states
    for k, tensor in model.net.state_dict().items():
        assert torch.equal(tensor, result.model.net.state_dict()[k]), k
    assert model.net.feature_std.ne(1).any()  # normalisation statistics came back with the weights
    save_run(result, tmp_path / "unkept", keep_weights=False)
    assert sorted(p.name for p in (tmp_path / "unkept").iterdir()) == sorted([LOSSES_CSV, MODEL_JSON])


@pytest.mark.parametrize("architecture", ["cellwise", "dense"])
def test_a_record_that_does_not_match_its_weights_or_training_settings_is_refused(tmp_path, data, architecture):
    v = resolve_variant({**SMALL, "architecture": architecture}, {"epochs": 1}, "test")
    result = train_variant(*data, v, run_key(0), device=CPU, progress=quiet)
    pt, js = tmp_path / MODEL_PT, tmp_path / MODEL_JSON
    save_run(result, tmp_path, keep_weights=True)
    load_checkpoint(pt, js, CPU)
    meta = json.loads(js.read_text())
    # Another lattice, edited consistently (n_states too): a cellwise net has the same weights on any lattice.
    edited = json.loads(json.dumps(meta))
    edited["variant"]["lattice"]["cells_forward"] += 2
    edited["n_states"] = build_lattice(resolve_variant({**SMALL, "cells_forward": 14}, {}, "t").lattice).n_states
    # A training setting that leaves the weights' shapes as they are (gamma, the SAM rings).
    gamma = json.loads(json.dumps(meta))
    gamma["variant"]["train"]["gamma"] = 0.5
    rings = json.loads(json.dumps(meta))
    rings["variant"]["features"]["sam_ring_edges"] = [0.25, 1.0, 3.0]
    for record in (edited, gamma, rings):
        js.write_text(json.dumps(record))
        with pytest.raises(ValueError, match=rf"{js}: the variant's lattice, features, model or train settings are "
                                             r"not those the model was trained with"):
            load_checkpoint(pt, js, CPU)
    # A forecast setting may differ: the network is the same.
    forecast_only = json.loads(json.dumps(meta))
    forecast_only["variant"]["predict"]["cv_blend"] = 0.5
    js.write_text(json.dumps(forecast_only))
    load_checkpoint(pt, js, CPU)
    # Other weights (one value changed) under the original record.
    js.write_text(json.dumps(meta))
    weights = {k: t.clone() for k, t in result.model.state_dict().items()}
    first = next(k for k, t in weights.items() if t.is_floating_point() and t.numel())
    weights[first].view(-1)[0] += 1.0
    torch.save(weights, pt)
    with pytest.raises(ValueError, match=rf"{pt}: its weights are not the ones {js} records"):
        load_checkpoint(pt, js, CPU)


def test_invalid_model_files_are_errors_naming_the_file(tmp_path, data):
    v = resolve_variant(SMALL, {"epochs": 1}, "test")
    result = train_variant(*data, v, run_key(0), device=CPU, progress=quiet)
    pt, js = tmp_path / MODEL_PT, tmp_path / MODEL_JSON
    save_run(result, tmp_path, keep_weights=True)
    good = js.read_text()
    js.write_text(good[: len(good) // 2])
    with pytest.raises(ValueError, match=rf"{js}: not a readable model record"):
        load_checkpoint(pt, js, CPU)
    js.write_text(good)
    pt.write_bytes(pt.read_bytes()[:100])
    with pytest.raises(ValueError, match=rf"{pt}: cannot read the state dict .*truncated or damaged"):
        load_checkpoint(pt, js, CPU)


def test_z_variant_on_data_without_z_is_refused(data):
    v = resolve_variant({**SMALL, "state_dims": ["x", "y", "z"]}, {}, "test")
    with pytest.raises(ValueError, match="height z"):
        train_variant(*data, v, run_key(0), device=CPU, progress=quiet)


def test_mirror_trains_on_each_window_and_its_mirror_image(data):
    from medirl.features import channel_names
    from medirl.lattice import mirror_path
    from medirl.model import build_reward_net
    from medirl.train import _demonstrations

    train, _ = data
    v = resolve_variant(SMALL, {"mirror": True, "architecture": "cellwise"}, "test")  # cellwise: no pooling
    lattice = build_lattice(v.lattice)
    names = channel_names(v.features)
    net = build_reward_net(v.model, len(names), lattice.coords)
    encoded, states, actions = _demonstrations(net, train, lattice, v, CPU, None, fit_normalisation=True)
    n = len(train)
    assert len(encoded) == len(states) == len(actions) == 2 * n
    flipped = mirror_path(states[:n].numpy(), actions[:n].numpy(), lattice)
    np.testing.assert_array_equal(states[n:].numpy(), flipped[0])
    np.testing.assert_array_equal(actions[n:].numpy(), flipped[1])
    # The statistics are those of the symmetric set: the lateral coordinate has mean 0 exactly.
    assert abs(float(net.feature_mean[names.index("coords_y")])) < 1e-6
    # The validation windows are not mirrored.
    assert len(_demonstrations(net, train, lattice, v, CPU, None)[0]) == n
    result = train_variant(train, data[1], resolve_variant(SMALL, {"mirror": True, "epochs": 2}, "test"), run_key(0),
                           CPU, progress=quiet)
    assert all(np.isfinite(row["train_loss"]) for row in result.history)


def test_an_ensemble_trains_its_members_independently_and_scores_their_mean_reward(tmp_path, data):
    single = resolve_variant(SMALL, {"early_stopping": False}, "test")
    triple = resolve_variant(SMALL, {"early_stopping": False, "ensemble_size": 3}, "test")
    one = train_variant(*data, single, run_key(5), device=CPU, progress=quiet)
    three = train_variant(*data, triple, run_key(5), device=CPU, progress=quiet)
    assert isinstance(one.model.net, RewardNet) and isinstance(three.model.net, RewardEnsemble)
    assert member_seeds(5, 3)[0] == 5 and len(set(member_seeds(5, 3))) == 3
    assert not set(member_seeds(5, 3)[1:]) & {0, 1, 2, 3, 4, 5, 6}  # no member shares a seed with another run
    members = three.model.net.members
    # member 0 is, weight for weight, the network the run without an ensemble trains
    for key, tensor in one.model.net.state_dict().items():
        assert torch.equal(members[0].state_dict()[key], tensor), key
    assert not torch.equal(members[1].body[0].weight, members[0].body[0].weight)
    # an ensemble of two members trained alone gives members 0 and 1 of the three: each trains on its own
    two = train_variant(*data, resolve_variant(SMALL, {"early_stopping": False, "ensemble_size": 2}, "test"),
                        run_key(5), device=CPU, progress=quiet)
    assert all(torch.equal(two.model.net.members[1].state_dict()[k], t) for k, t in members[1].state_dict().items())
    # the validation loss is the averaged reward's, not a member's
    train, val = data
    lattice, v = three.model.lattice, triple
    geometry = window_geometry(val, v.lattice)
    states, actions = (torch.from_numpy(a) for a in expert_states(val, lattice, geometry))
    features = torch.from_numpy(compute_features(val, lattice, geometry, v.features)[0])
    with torch.no_grad():
        encoded = three.model.net.normalise(three.model.net.reduce(features))
        loss = batch_loss(three.model.net, encoded, states, actions, lattice.next_state, lattice.start_index, v.train)
        member_loss = batch_loss(members[0], encoded, states, actions, lattice.next_state, lattice.start_index, v.train)
    assert three.history[-1]["val_loss"] == pytest.approx(float(loss), rel=1e-5)
    assert float(loss) != pytest.approx(float(member_loss), rel=1e-3)
    # the same seed: the same ensemble; the saved ensemble loads back with weights_only
    again = train_variant(*data, triple, run_key(5), device=CPU, progress=quiet)
    assert again.history == three.history
    save_run(three, tmp_path / "m", keep_weights=True)
    model = load_checkpoint(tmp_path / "m" / MODEL_PT, tmp_path / "m" / MODEL_JSON, CPU)
    assert isinstance(model.net, RewardEnsemble) and len(model.net.members) == 3
    with torch.no_grad():
        torch.testing.assert_close(model.net.rewards(features)[0], three.model.net.rewards(features)[0])


def test_a_goal_reward_is_learned_from_zero_and_changes_no_other_initial_weight(data):
    plain = resolve_variant(SMALL, {"epochs": 2, "action_reward": True}, "test")
    goal = resolve_variant(SMALL, {"epochs": 2, "action_reward": True, "goal_reward": True}, "test")
    lattice = build_lattice(goal.lattice)
    without, with_goal = (build_model(v, 9, lattice, seed=3) for v in (plain, goal))
    assert not any(k.startswith("goal_head") for k in without.state_dict())
    for key, tensor in without.state_dict().items():  # the head is built last: the rest starts the same
        assert torch.equal(with_goal.state_dict()[key], tensor), key
    encoded = with_goal.normalise(with_goal.reduce(torch.randn(4, lattice.n_states, 9)))  # dense: pooled
    assert without.terminal_reward_from_encoded(encoded) is None
    assert torch.equal(with_goal.terminal_reward_from_encoded(encoded), torch.zeros(4, lattice.n_states))
    result = train_variant(*data, goal, run_key(0), device=CPU, progress=quiet)
    head = result.model.net.goal_head[-1]
    assert head.weight.abs().sum() > 0  # the MaxEnt gradient reaches the goal head
    train_losses = [row["train_loss"] for row in result.history]
    assert train_losses[-1] < train_losses[0]
    # the forecast reads the goal: the same net with its goal zeroed forecasts otherwise
    learned = forecast(result.model.net, goal, result.model.lattice, data[1], seed=0, device=CPU)
    torch.nn.init.zeros_(head.weight)
    torch.nn.init.zeros_(head.bias)
    zeroed = forecast(result.model.net, goal, result.model.lattice, data[1], seed=0, device=CPU)
    assert np.abs(learned.mean - zeroed.mean).max() > 1e-4
