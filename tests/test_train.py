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
from medirl.train import batch_loss, load_checkpoint, save_run, train_variant, trained_run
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
    forecast_only = {"timing": "expected_moves", "oversample": 80, "reduction": "none", "cv_blend": 0.5,
                     "n_samples": 10, "kde_samples": 50, "deterministic_from": ["other"]}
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


def test_a_forecast_only_entry_runs_with_the_network_its_parent_trained(tmp_path, data, monkeypatch):
    """trained_run: the parent's kept network, losses and training fields, the child's run and forecast
    settings; the very result training the child would give (the same weights, the same history)."""
    monkeypatch.chdir(tmp_path)  # run paths are relative to the study folder
    parent = resolve_variant(SMALL, {"cv_blend": 0.5}, "test")
    child = resolve_variant(SMALL, {"cv_blend": 0.0, "reduction": "none"}, "test")
    source, run = run_key(2), dataclasses.replace(run_key(2), method="child")
    trained = train_variant(*data, parent, source, device=CPU, progress=quiet)
    save_run(trained, source.train_dir(), keep_weights=True, n_test=5, forecast_seconds=0.5)
    result = trained_run(source, child, run, CPU)
    record = result.model.record
    assert record.run == run and record.variant == child and record.trained_by == source
    assert record.train_seconds == 0.0 and record.epoch_seconds == () and record.n_test is None
    assert record.state_dict_sha256 == trained.model.record.state_dict_sha256
    assert result.history == trained.history
    own = train_variant(*data, child, run, device=CPU, progress=quiet)
    assert own.history == result.history
    assert all(torch.equal(own.model.state_dict()[k], t) for k, t in result.model.state_dict().items())
    # Another training setting, or another seed, is refused naming the parent's record.
    for variant, other in ((resolve_variant(SMALL, {"gamma": 0.5}, "test"), run),
                           (child, dataclasses.replace(run, seed=3))):
        with pytest.raises(ValueError, match=f"{source.model_json()}: .*cannot forecast with this network"):
            trained_run(source, variant, other, CPU)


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


def test_inputs_and_their_statistics_do_not_depend_on_the_chunks(data, monkeypatch):
    """The inputs are written chunk by chunk into one tensor (the mirror images after every window), and
    the channel statistics are accumulated in float64 chunks: the same inputs as one pass over the
    windows, and the statistics of the whole set (float64 mean and population std) to float32 rounding."""
    import medirl.train as train
    from medirl.features import channel_names, compute_features, mirror_features
    from medirl.model import build_reward_net

    windows, _ = data
    v = resolve_variant(SMALL, {"architecture": "cellwise"}, "test")
    lattice = build_lattice(v.lattice)
    geometry = window_geometry(windows, v.lattice)
    net = build_reward_net(v.model, len(channel_names(v.features)), lattice.coords)
    features, _ = compute_features(windows, lattice, geometry, v.features)
    whole = torch.from_numpy(np.concatenate([features, mirror_features(features, lattice, v.features)]))
    monkeypatch.setattr(train, "FEATURE_CHUNK", 10)  # 64 windows: 7 chunks, the last a short one
    monkeypatch.setattr(train, "STATS_CHUNK", 1000)  # rows of (window, state): many chunks
    inputs = train.prepare_inputs(net, windows, lattice, geometry, v.features, mirror=True)
    assert torch.equal(inputs, whole)
    mean, std = train._channel_stats(inputs)
    flat = whole.reshape(-1, whole.shape[-1]).double()
    torch.testing.assert_close(mean, flat.mean(dim=0).float(), rtol=1e-6, atol=1e-12)
    torch.testing.assert_close(std, flat.std(dim=0, correction=0).float(), rtol=1e-6, atol=1e-12)
    assert std.gt(0).any() and mean.ne(0).any()
    with pytest.raises(ValueError, match="no windows"):
        train.prepare_inputs(net, windows.take(np.arange(0)), lattice, geometry.take(slice(0, 0)), v.features)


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
