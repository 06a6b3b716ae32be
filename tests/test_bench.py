"""Tests of ``python -m medirl.bench`` and of the plain references it times."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import REPO, load_config
from factories import random_walkers
from medirl.bench import BenchConfig, lattice_next_state, main, time_forecasts
from medirl.data.windows import SplitData
from medirl.mdp import soft_value_iteration, state_visitation
from medirl.transitions import validate_transitions
from medirl.mdp_reference import plain_soft_value_iteration, plain_state_visitation
from medirl.study import Study


def test_quick_run_prints_report_and_json():
    done = subprocess.run(
        [sys.executable, "-m", "medirl.bench", "--quick", "--json"],
        capture_output=True, text=True, timeout=300, check=True,
    )
    lines = done.stdout.strip().splitlines()
    assert lines[0].startswith("torch ") and f"{torch.get_num_threads()} CPU thread" in lines[0]
    assert any(line.startswith("(d) training step, paper-width net") for line in lines)
    assert any(line.startswith("(e) rollout sampler") for line in lines)
    result = json.loads(lines[-1])
    assert result["sample_moves"] == 4 * 10 * 12
    assert result["states"] == 36 and result["actions"] == 9 and result["horizon"] == 5
    assert result["updates_per_call"] == 2 * 4 * 5 * 36 * 9
    for key in (
        "mdp_inference_updates_per_s", "mdp_training_updates_per_s", "plain_inference_updates_per_s",
        "plain_training_updates_per_s", "oracle_updates_per_s", "speedup_vs_oracle",
        "train_maxent_windows_per_s", "train_mse_windows_per_s", "train_core_windows_per_s",
        "sampler_moves_per_s", "multinomial_moves_per_s", "sampler_speedup",
    ):
        assert math.isfinite(result[key]) and result[key] > 0, key
    # The paper's widths: the dense net has hidden layers of 4096 and 2048 units.
    n_in, n_states = result["train_input"], result["train_states"]
    assert result["train_parameters"] == (n_in + 1) * 4096 + 4097 * 2048 + 2049 * n_states


def test_lattice_next_state_is_the_king_move_grid():
    table = lattice_next_state(4)
    validate_transitions(table)
    assert table.shape == (16, 9)
    assert (table[:, 0] == torch.arange(16)).all()  # action 0 = stay
    assert int((table >= 0).sum(dim=1)[5]) == 9  # an interior cell has every move
    assert int((table >= 0).sum(dim=1)[0]) == 4  # a corner: stay + 3 moves
    for a in range(9):  # every action is injective (a shift)
        targets = table[:, a][table[:, a] >= 0]
        assert len(targets.unique()) == len(targets)


@pytest.mark.parametrize("gamma", [1.0, 0.7])
def test_plain_references_agree_with_mdp(gamma):
    """The timed reference computes the same quantity, so the speed ratio compares like with like."""
    table = lattice_next_state(5)
    reward = torch.randn(3, 25, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    start = torch.zeros(25, dtype=torch.float64)
    start[12] = 1.0
    plain = plain_soft_value_iteration(reward, table, 6, gamma)
    ours = soft_value_iteration(reward, table, 6, gamma)
    torch.testing.assert_close(plain, ours)
    torch.testing.assert_close(plain_state_visitation(plain, table, start), state_visitation(ours, table, start))


def test_bench_config_from_dict_names_the_key():
    assert BenchConfig.from_dict({"side": 8}).side == 8
    with pytest.raises(ValueError, match=r"bench\.sides: unknown key"):
        BenchConfig.from_dict({"sides": 8})
    with pytest.raises(ValueError, match=r"bench\.gamma"):
        BenchConfig.from_dict({"gamma": 0.0})
    with pytest.raises(ValueError, match=r"bench\.batch"):
        BenchConfig.from_dict({"batch": 0})


def test_the_forecast_line_times_a_variant_and_cv_sampled_on_a_window_file(tmp_path, capsys):
    data = SplitData(train=random_walkers(12, seed=1), val=random_walkers(4, seed=2), test=random_walkers(6, seed=3))
    study = Study.from_config(load_config())
    result = time_forecasts(data, study, "original", n=4, rounds=3)
    assert result["forecast_windows"] == 4 and result["forecast_draws"] == study.sampler["draws"]
    assert result["forecast_rounds"] == 3 and len(result["forecast_speedups"]) == 3
    assert result["forecast_speedup"] == pytest.approx(float(np.median(result["forecast_speedups"])))
    assert result["forecast_windows_per_s"] > 0 and result["cv_sampled_windows_per_s"] > 0
    # Each beside its plain reference on the same windows.
    for name, reference in (("forecast", "reference"), ("cv_sampled", "cv_sampled_reference")):
        assert result[f"{reference}_windows_per_s"] > 0 and result[f"{name}_speedup"] > 0
    with pytest.raises(ValueError, match="rounds"):
        time_forecasts(data, study, "original", n=4, rounds=0)
    path = tmp_path / "draw.npz"
    data.save(path)
    config = str(REPO / "config/config.yaml")
    assert main(["forecast", "--windows", str(path), "--config", config, "--variant", "no_discount", "--n", "2",
                 "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    assert "(f) forecast of 2 test windows" in out and "x its plain reference" in out
    with pytest.raises(SystemExit) as exit_:
        main(["forecast", "--windows", str(path), "--config", config, "--variant", "nosuch"])
    assert exit_.value.code == 2 and "--variant 'nosuch': not an ablations entry" in capsys.readouterr().err
