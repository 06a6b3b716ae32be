"""Job times of a finished study (medirl.jobtimes): a model job's overhead from its benchmark and its run records."""

import pytest

from factories import run_record
from medirl.blend import GRID, BlendFit
from medirl.jobtimes import model_overhead
from medirl.layout import ModelJob

JOB = ModelJob("eth_ucy", "zara1", "tiny", "original")


def write_job(root, wall_s, records):
    bench = root / JOB.benchmark("model")
    bench.parent.mkdir(parents=True, exist_ok=True)
    bench.write_text(f"s\tcpu_time\n{wall_s}\t{wall_s - 1}\n")
    for record in records:
        path = root / record.run.model_json()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(record.to_json())


def test_the_overhead_is_the_wall_time_less_every_runs_epochs_and_forecast(tmp_path):
    write_job(tmp_path, 10.0, [run_record(JOB.run(0), epoch_seconds=(1.0, 2.0), forecast_seconds=0.5, n_train=20),
                               run_record(JOB.run(1), epoch_seconds=(1.5,), forecast_seconds=0.25, n_train=30)])
    summary = model_overhead(tmp_path)
    assert summary.runs == 2 and summary.n_train == 25 and summary.epoch_s == 4.5 and summary.forecast_s == 0.75
    assert summary.overhead_s == pytest.approx(4.75) and summary.overhead_per_run_s == pytest.approx(4.75 / 2)


def test_a_fitted_blend_s_validation_forecast_counts_as_forecasting(tmp_path):
    fit = BlendFit(weight=0.5, grid=GRID, val_ade=tuple(1.0 for _ in GRID), n_val=40, seconds=0.4)
    write_job(tmp_path, 10.0, [run_record(JOB.run(0), epoch_seconds=(1.0, 2.0), forecast_seconds=0.5, cv_blend_fit=fit)])
    summary = model_overhead(tmp_path)
    assert summary.forecast_s == pytest.approx(0.9) and summary.overhead_s == pytest.approx(10.0 - 3.0 - 0.9)


def test_a_run_that_was_not_scored_is_named(tmp_path):
    unscored = run_record(JOB.run(1), forecast_seconds=None, n_test=None)
    write_job(tmp_path, 10.0, [run_record(JOB.run(0)), unscored])
    with pytest.raises(ValueError, match=rf"{tmp_path / unscored.run.model_json()}: the run was not scored"):
        model_overhead(tmp_path)


def test_a_job_without_run_records_is_named(tmp_path):
    write_job(tmp_path, 10.0, [])
    with pytest.raises(ValueError, match=r"seed\*/model.json: no such file"):
        model_overhead(tmp_path)
