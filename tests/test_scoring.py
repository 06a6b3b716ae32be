"""Scoring a trained model's run (medirl.scoring.score_run): the job's sequence, from memory or from disk."""

import numpy as np
import pandas as pd
import pytest
import torch

from factories import random_walkers, run_key
from medirl.layout import MODEL_JSON, MODEL_PT
from medirl.scoring import score_run
from medirl.train import load_checkpoint, save_run, train_variant
from medirl.variant import resolve_variant

CPU = torch.device("cpu")
SMALL = {"state_dims": ["x", "y"], "hidden_sizes": [16], "cells_forward": 10, "cells_back": 1, "cells_side": 3,
         "epochs": 2, "patience": 2, "batch_size": 16, "n_samples": 5, "oversample": 10, "kde_samples": 10}


@pytest.fixture(scope="module")
def trained():
    v = resolve_variant(SMALL, {}, "test")
    return train_variant(random_walkers(48, seed=0), random_walkers(12, seed=1), v, run_key(seed=4), CPU,
                         progress=lambda m: None)


def test_a_kept_model_scores_as_the_trained_one_did(tmp_path, trained):
    # The job scores the model it just trained; the CLI and the scene figures score it from disk.
    test = random_walkers(9, seed=2)
    in_job = score_run(trained.model, test, CPU)
    save_run(trained, tmp_path, keep_weights=True, n_test=len(test), forecast_seconds=in_job.seconds)
    loaded = score_run(load_checkpoint(tmp_path / MODEL_PT, tmp_path / MODEL_JSON, CPU), test, CPU)
    pd.testing.assert_frame_equal(loaded.errors, in_job.errors)
    assert list(in_job.errors["window_id"]) == list(test.window_id) and in_job.seconds > 0
    assert in_job.errors["ade_best20"].notna().all() and in_job.forecast.samples.shape[:2] == (9, 5)


def test_the_samples_are_seeded_by_the_run_unless_told(trained):
    test = random_walkers(9, seed=2)
    default = score_run(trained.model, test, CPU)
    same = score_run(trained.model, test, CPU, seed=4)  # the run's seed (run_key(seed=4))
    other = score_run(trained.model, test, CPU, seed=5)
    np.testing.assert_array_equal(default.forecast.samples, same.forecast.samples)
    assert not np.array_equal(default.forecast.samples, other.forecast.samples)
    np.testing.assert_array_equal(default.forecast.mean, other.forecast.mean)  # the deterministic forecast is not sampled


def test_errors_are_written_as_the_eval_file(tmp_path, trained):
    score = score_run(trained.model, random_walkers(3, seed=2), CPU)
    path = tmp_path / "sub" / "seed4.csv"
    score.write_errors(path)
    pd.testing.assert_frame_equal(pd.read_csv(path, dtype={"window_id": str}), score.errors, check_dtype=False)
