"""cv_blend: fit (medirl.blend): the weight fitted on a run's validation windows, recorded, and forecast with."""

import copy
import dataclasses
import json
import re

import numpy as np
import pytest
import torch

from conftest import load_config, without_the_choice
from factories import make_windows, random_walkers, run_key, run_record, walker
from medirl.baselines import constant_velocity
from medirl.blend import GRID, BlendFit, blend_ades, choose_weight, fit_blend
from medirl.layout import MODEL_JSON
from medirl.predict import forecast
from medirl.record import read_record
from medirl.scoring import fit_forecast_settings, score_run
from medirl.settings import FIT
from medirl.study import Study
from medirl.train import train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
TINY = {"state_dims": ["x", "y"], "hidden_sizes": [16], "cells_forward": 10, "cells_back": 1, "cells_side": 3,
        "epochs": 1, "oversample": 20, "kde_samples": 20, "timing": "median", "cv_blend": FIT}


@pytest.fixture(scope="module")
def trained():
    """A tiny variant with ``cv_blend: fit``, trained one epoch (its record has no fit yet), and its
    validation and test windows."""
    variant = resolve_variant(TINY, {}, "t")
    train, val, test = random_walkers(24, seed=0), random_walkers(10, seed=5), random_walkers(6, seed=1)
    result = train_variant(train, val, variant, run_key(seed=2), CPU, progress=lambda m: None)
    return result.model, val, test


def _straight(speeds):
    """Walkers along +x, one per speed: constant velocity continues each exactly."""
    return make_windows([walker(speed=s) for s in speeds])


def test_the_fit_picks_the_grid_weight_of_lowest_validation_ade_computed_by_hand():
    windows = _straight([1.0, 1.5])
    cv = constant_velocity(windows.obs)
    origin = windows.obs[:, -1:, :2]
    policy = np.broadcast_to(origin, cv.shape).copy()  # a policy that stands still at the last position
    # The truth walks 0.33 of constant velocity's way: the blend at w is (w - 0.33) x (cv - origin) from it,
    # so its ADE is |w - 0.33| x the mean over windows and steps of |cv - origin|.
    truth = origin + 0.33 * (cv - origin)
    reach = np.linalg.norm(cv - origin, axis=-1).mean()
    fit = fit_blend(policy, windows.obs, truth, seconds=1.5)
    np.testing.assert_allclose(fit.val_ade, [abs(w - 0.33) * reach for w in GRID], atol=1e-12)
    assert fit.weight == 0.35 and fit.grid == GRID and fit.n_val == 2 and fit.seconds == 1.5  # not 0.3: 0.03 from it
    np.testing.assert_array_equal(blend_ades(policy, cv, truth), fit.val_ade)


def test_the_grid_is_0_to_1_in_steps_of_0_05_and_a_tie_goes_to_the_smaller_weight():
    assert GRID[0] == 0.0 and GRID[-1] == 1.0 and len(GRID) == 21 and GRID[7] == 0.35
    assert all(b > a for a, b in zip(GRID, GRID[1:]))
    ades = np.ones(len(GRID))
    ades[[4, 8]] = 0.5  # 0.2 and 0.4 tie
    assert choose_weight(ades) == 0.2
    with pytest.raises(ValueError, match="one finite ADE per grid weight"):
        choose_weight(np.ones(5))
    with pytest.raises(ValueError, match="no windows"):
        blend_ades(np.zeros((0, 12, 2)), np.zeros((0, 12, 2)), np.zeros((0, 12, 2)))


def test_fitting_forecasts_the_validation_windows_unblended_and_records_the_minimiser(trained):
    model, val, _ = trained
    assert model.record.cv_blend_fit is None
    fitted = fit_forecast_settings(model, val, CPU)
    fit = fitted.record.cv_blend_fit
    unblended = resolve_variant(TINY, {"cv_blend": 0.0}, "t")
    policy = forecast(model.net, unblended, model.lattice, val, seed=2, device=CPU).mean
    expected = blend_ades(policy, constant_velocity(val.obs), val.fut)
    np.testing.assert_allclose(fit.val_ade, expected, atol=1e-12)
    assert fit.weight == choose_weight(expected) and fit.n_val == len(val)
    assert fitted.net is model.net and fitted.variant == model.variant  # the network and the settings as trained
    # Deterministic: fitted again, the same weight and numbers.
    again = fit_forecast_settings(model, val, CPU).record.cv_blend_fit
    assert dataclasses.replace(again, seconds=0) == dataclasses.replace(fit, seconds=0)
    # A variant with a fixed weight fits nothing; a fit without validation windows is refused.
    fixed = dataclasses.replace(model, record=dataclasses.replace(
        model.record, variant=resolve_variant(TINY, {"cv_blend": 0.5}, "t")))
    assert fit_forecast_settings(fixed, val, CPU) is fixed
    with pytest.raises(ValueError, match="no validation windows"):
        fit_forecast_settings(model, val.take([]), CPU)


def test_the_test_forecast_uses_the_recorded_weight(trained):
    model, val, test = trained
    fitted = fit_forecast_settings(model, val, CPU)
    recorded = dataclasses.replace(fitted, record=dataclasses.replace(
        fitted.record, cv_blend_fit=dataclasses.replace(fitted.record.cv_blend_fit, weight=0.8)))
    got = score_run(recorded, test, CPU).forecast

    def fixed(weight):
        variant = resolve_variant(TINY, {"cv_blend": weight}, "t")
        return forecast(model.net, variant, model.lattice, test, seed=2, device=CPU)

    np.testing.assert_array_equal(got.mean, fixed(0.8).mean)  # as a variant with the recorded weight fixed
    np.testing.assert_array_equal(got.raw_samples, fixed(0.8).raw_samples)
    assert np.abs(got.mean - fixed(0.5).mean).max() > 1e-3  # not the constant blend of 0.5
    with pytest.raises(ValueError, match=r"cv_blend is 'fit' but the record holds no fitted weight"):
        score_run(model, test, CPU)


def test_a_record_with_a_fit_round_trips_and_one_without_the_field_reads_as_none(tmp_path):
    variant = resolve_variant({}, {"cv_blend": FIT}, "t")
    fit = BlendFit(weight=0.35, grid=GRID, val_ade=tuple(0.5 + abs(w - 0.35) for w in GRID), n_val=40, seconds=0.7)
    record = run_record(run_key(seed=1, method="extended"), variant=variant, cv_blend_fit=fit)
    path = tmp_path / MODEL_JSON
    path.write_text(record.to_json())
    back = read_record(path)
    assert back == record and back.cv_blend_fit.weight == 0.35 and back.forecast_variant.predict.cv_blend == 0.35
    assert back.variant.predict.cv_blend == FIT  # the setting as configured stays in the record
    plain = json.loads(run_record().to_json())
    del plain["cv_blend_fit"]  # a run that fitted nothing, written before the field existed
    path.write_text(json.dumps(plain))
    assert read_record(path).cv_blend_fit is None


@pytest.mark.parametrize("bad, message", [("fitt", "expected a finite number or 'fit', got 'fitt'"),
                                          (1.5, "must be in [0, 1] or 'fit', got 1.5")])
def test_a_bad_cv_blend_is_a_startup_error_naming_the_key(bad, message):
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["ablations"]["extended"]["cv_blend"] = bad
    with pytest.raises(ValueError, match=re.escape(f"ablations.extended.cv_blend: {message}")):
        Study.from_config(config)


def test_fit_on_a_subset_scored_on_its_validation_windows_is_a_startup_error():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["subset_variants"]["tiny_val"] = ["original", "extended"]
    config["ablations"]["extended"]["cv_blend"] = FIT
    with pytest.raises(ValueError, match=r"ablations\.extended\.cv_blend: 'fit'.*subsets\.tiny_val \(score_on: val\)"):
        Study.from_config(config)
    config["ablations"]["extended"]["cv_blend"] = 0.5
    Study.from_config(without_the_choice(config))  # the choice is made on validation windows too (test_study.py)


def test_a_kept_fitted_model_re_forecasts_with_its_recorded_weight_from_the_command_line(trained, tmp_path, capsys):
    from medirl.cli import main
    from medirl.data.windows import SplitData
    from medirl.layout import MODEL_PT
    from medirl.train import TrainResult, save_run

    model, val, test = trained
    fitted = fit_forecast_settings(model, val, CPU)
    save_run(TrainResult(model=fitted, history=({"epoch": 1, "train_loss": 1.0, "val_loss": 1.0},)), tmp_path / "run",
             keep_weights=True)
    assert read_record(tmp_path / "run" / MODEL_JSON).cv_blend_fit == fitted.record.cv_blend_fit
    SplitData(train=val, val=val, test=test).save(tmp_path / "windows.npz")
    command = ["forecast", "--model", str(tmp_path / "run" / MODEL_PT), "--windows", str(tmp_path / "windows.npz")]
    assert main([*command, "--out", str(tmp_path / "errors.csv")]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["cv_blend"] == fitted.record.cv_blend_fit.weight
    score_run(fitted, test, CPU).write_errors(tmp_path / "expected.csv")
    assert (tmp_path / "errors.csv").read_bytes() == (tmp_path / "expected.csv").read_bytes()
    assert main([*command, "--set", "cv_blend=0.25"]) == 0  # another weight, for this forecast only
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["cv_blend"] == 0.25
