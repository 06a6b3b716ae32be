"""The deterministic forecast's network chosen per run on its validation windows (medirl.choice,
medirl.scoring.choose_deterministic, score_run's ``deterministic``), and its record and kept-file path."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from factories import random_walkers, run_key
from medirl.choice import MARGIN, DeterministicChoice, choose
from medirl.metrics import ade
from medirl.record import RunRecord
from medirl.scoring import choose_deterministic, fit_forecast_settings, score_run
from medirl.train import chosen_network, save_run, train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SMALL = {"state_dims": ["x", "y"], "hidden_sizes": [16], "cells_forward": 10, "cells_back": 1, "cells_side": 3,
         "epochs": 2, "patience": 2, "batch_size": 16, "n_samples": 20, "oversample": 24, "kde_samples": 10,
         "timing": "median", "cv_blend": "fit"}


def test_another_network_is_chosen_only_beyond_the_margin():
    names = ("own", "a", "b")
    assert choose(names, (0.40, 0.40 - MARGIN, 0.41)) == "a"            # exactly the margin: chosen
    assert choose(names, (0.40, 0.40 - MARGIN / 2, 0.41)) == "own"      # within it: a tie, the run's own
    assert choose(names, (0.40, 0.38, 0.37)) == "b"                     # the lowest of the others
    assert choose(names, (0.40, 0.37, 0.37)) == "a"                     # of equal ones, the first named
    assert choose(("own",), (0.5,)) == "own"
    with pytest.raises(ValueError, match="one validation ADE per candidate"):
        choose(names, (0.4, 0.3))


def test_a_choice_holds_one_weight_and_ade_per_candidate():
    choice = DeterministicChoice(candidates=("own", "a"), weights=(0.5, 0.25), val_ade=(0.4, 0.3), n_val=7, chosen="a")
    assert choice.weight == 0.25 and choice.chose_other
    with pytest.raises(ValueError, match="one of each per candidate"):
        DeterministicChoice(candidates=("own", "a"), weights=(0.5,), val_ade=(0.4, 0.3), n_val=7, chosen="a")
    with pytest.raises(ValueError, match="one of each per candidate"):
        DeterministicChoice(candidates=("own", "a"), weights=(0.5, 0.2), val_ade=(0.4, 0.3), n_val=7, chosen="c")


@pytest.fixture(scope="module")
def pair():
    """A run of ``own`` (deterministic_from: [king]) and of ``king`` (another lattice), same cell and seed."""
    train, val = random_walkers(48, seed=0), random_walkers(16, seed=1)
    own_variant = resolve_variant(SMALL, {"deterministic_from": ["king"]}, "own")
    king_variant = resolve_variant(SMALL, {"cells_forward": 6, "cells_side": 2}, "king")
    own = train_variant(train, val, own_variant, run_key(seed=3, method="own"), CPU, progress=lambda m: None)
    king = train_variant(train, val, king_variant, run_key(seed=3, method="king"), CPU, progress=lambda m: None)
    return (fit_forecast_settings(own.model, val, CPU), fit_forecast_settings(king.model, val, CPU), val, own, king)


def test_the_choice_compares_each_network_at_its_fitted_weight_on_the_validation_windows(pair):
    own, king, val, *_ = pair
    chosen = choose_deterministic(own, [king], val, CPU)
    choice = chosen.record.deterministic_choice
    assert choice.candidates == ("own", "king") and choice.n_val == len(val)
    # each candidate's ADE is its own fit's lowest, at its own fitted weight
    assert choice.val_ade == (min(own.record.cv_blend_fit.val_ade), min(king.record.cv_blend_fit.val_ade))
    assert choice.weights == (own.record.cv_blend_fit.weight, king.record.cv_blend_fit.weight)
    assert choice.chosen == choose(choice.candidates, choice.val_ade)
    assert chosen.net is own.net  # nothing retrained


def test_a_fixed_blend_weight_is_every_candidates_weight(pair):
    own, king, val, *_ = pair
    fixed = dataclasses.replace(own.variant, predict=dataclasses.replace(own.variant.predict, cv_blend=0.0))
    model = dataclasses.replace(own, record=dataclasses.replace(own.record, variant=fixed, cv_blend_fit=None))
    choice = choose_deterministic(model, [king], val, CPU).record.deterministic_choice
    assert choice.weights == (0.0, 0.0)
    # at w = 0 each candidate's ADE is its unblended forecast's: the grid's first point
    np.testing.assert_allclose(choice.val_ade, (own.record.cv_blend_fit.val_ade[0],
                                                king.record.cv_blend_fit.val_ade[0]))


def test_the_chosen_network_gives_the_deterministic_forecast_and_the_own_one_the_samples(pair):
    own, king, _, *_ = pair
    test = random_walkers(9, seed=2)
    choice = DeterministicChoice(candidates=("own", "king"), weights=(0.5, 0.25), val_ade=(0.4, 0.3), n_val=16,
                                 chosen="king")
    model = dataclasses.replace(own, record=dataclasses.replace(own.record, deterministic_choice=choice))
    mixed = score_run(model, test, CPU, deterministic=king)
    alone = score_run(own, test, CPU)  # its own network alone (its record chose nothing)
    king_at = dataclasses.replace(king.variant, predict=dataclasses.replace(king.variant.predict, cv_blend=0.25))
    king_alone = score_run(dataclasses.replace(king, record=dataclasses.replace(king.record, variant=king_at)),
                           test, CPU, seed=own.record.run.seed)
    np.testing.assert_allclose(mixed.forecast.mean, king_alone.forecast.mean)
    np.testing.assert_allclose(mixed.errors["ade"], ade(king_alone.forecast.mean, test.fut))
    # the K-means set: the chosen deterministic forecast first, then the own network's representatives
    np.testing.assert_array_equal(mixed.forecast.samples[:, 0], mixed.forecast.mean)
    np.testing.assert_array_equal(mixed.forecast.samples[:, 1:], alone.forecast.samples[:, 1:])
    np.testing.assert_array_equal(mixed.forecast.raw_samples, alone.forecast.raw_samples)
    np.testing.assert_array_equal(mixed.errors["kde_nll"], alone.errors["kde_nll"])
    with pytest.raises(ValueError, match="its record chose king"):
        score_run(model, test, CPU)
    with pytest.raises(ValueError, match="but king was given"):
        score_run(own, test, CPU, deterministic=king)


def test_candidates_must_be_the_named_entries_of_the_same_cell_and_seed(pair):
    own, king, val, *_ = pair
    with pytest.raises(ValueError, match=r"deterministic_from is \['king'\], but the networks of \[\] were given"):
        choose_deterministic(own, [], val, CPU)
    other_seed = dataclasses.replace(king, record=dataclasses.replace(king.record, run=run_key(seed=4, method="king")))
    with pytest.raises(ValueError, match="another cell or with another seed"):
        choose_deterministic(own, [other_seed], val, CPU)
    with pytest.raises(ValueError, match="no validation windows"):
        choose_deterministic(own, [king], val.take([]), CPU)
    assert choose_deterministic(king, [], val, CPU) is king  # an entry that names none chooses nothing


def test_the_record_keeps_the_choice_and_the_kept_network_is_found_beside_the_run(tmp_path, pair):
    own, king, val, own_result, king_result = pair
    chosen = choose_deterministic(own, [king], val, CPU)
    forced = dataclasses.replace(chosen.record.deterministic_choice, chosen="king")
    record = dataclasses.replace(chosen.record, deterministic_choice=forced)
    again = RunRecord.from_dict(json.loads(record.to_json()), where="model.json")
    assert again.deterministic_choice == forced
    study = tmp_path / "results" / "train" / "d" / "s" / "sub"
    own_dir, king_dir = study / "own" / "seed3", study / "king" / "seed3"
    with pytest.raises(ValueError, match="whose kept .* is missing"):
        chosen_network(record, CPU, beside=own_dir / "model.pt")
    save_run(king_result, king_dir, keep_weights=True, n_test=None, forecast_seconds=None)
    found = chosen_network(record, CPU, beside=own_dir / "model.pt")
    assert found.record.run.method == "king" and found.record.run.seed == 3
    assert chosen_network(dataclasses.replace(record, deterministic_choice=None), CPU, beside=own_dir / "model.pt") is None


def test_a_kept_run_that_chose_another_network_re_forecasts_with_it_from_the_command_line(tmp_path, pair, capsys):
    from medirl.cli import main
    from medirl.data.windows import SplitData
    from medirl.train import TrainResult

    own, king, val, own_result, king_result = pair
    test = random_walkers(7, seed=5)
    chosen = choose_deterministic(own, [king], val, CPU)
    forced = dataclasses.replace(chosen.record.deterministic_choice, chosen="king")
    model = dataclasses.replace(chosen, record=dataclasses.replace(chosen.record, deterministic_choice=forced))
    train = tmp_path / "results" / "train" / "d" / "s" / "sub"
    save_run(TrainResult(model=model, history=own_result.history), train / "own" / "seed3", keep_weights=True)
    save_run(king_result, train / "king" / "seed3", keep_weights=True)
    SplitData(train=val, val=val, test=test).save(tmp_path / "windows.npz")
    command = ["forecast", "--model", str(train / "own" / "seed3" / "model.pt"), "--windows",
               str(tmp_path / "windows.npz")]
    assert main([*command, "--out", str(tmp_path / "errors.csv")]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["deterministic_from"] == "king"
    score_run(model, test, CPU, deterministic=king).write_errors(tmp_path / "expected.csv")
    assert (tmp_path / "errors.csv").read_bytes() == (tmp_path / "expected.csv").read_bytes()
    # its own network alone, on request
    assert main([*command, "--set", "deterministic_from=[]", "--out", str(tmp_path / "own.csv")]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["deterministic_from"] is None
    score_run(own, test, CPU).write_errors(tmp_path / "own_expected.csv")
    assert (tmp_path / "own.csv").read_bytes() == (tmp_path / "own_expected.csv").read_bytes()
    assert main([*command, "--set", "deterministic_from=[king]"]) == 2  # chosen in the model job only
    assert "--set deterministic_from: only []" in capsys.readouterr().err
