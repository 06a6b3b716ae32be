"""``python -m medirl baseline``: JSON on the last line, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import MIRROR

from medirl.cli import build_parser, main
from medirl.report.published import CV_PROTOCOL

REPO = Path(__file__).resolve().parents[1]
# Relative values are relative to the repository root, as in the README's test command.
needs_data = pytest.mark.data("thor_magni")


def args(tmp: Path, *extra: str) -> list[str]:
    return ["baseline", "--config", str(REPO / "config" / "datasets.yaml"), "--data-dir", str(tmp / "data"),
            "--cache-dir", str(tmp / "cache"), *extra]


@needs_data
def test_baseline_json_last_line(tmp_path, capsys):
    rc = main(args(tmp_path, "--dataset", "thor_magni", "--split", "scenario5", "--method", "linear",
                   "--data-mirror", str(MIRROR), "--json"))
    out = capsys.readouterr().out.strip().splitlines()
    assert rc == 0
    result = json.loads(out[-1])
    assert result["n_windows"] == 151 and result["method"] == "linear"
    assert {"ade", "fde", "nl_ade", "nl_fraction"} <= set(result) and result["ade"] > 0
    assert (tmp_path / "cache" / "thor_magni" / "scenario5.npz").is_file()


@needs_data
def test_module_entry_point_eth_cv(tmp_path):
    """The documented command, as a subprocess (fetches from the mirror, loads eth, scores CV)."""
    proc = subprocess.run([sys.executable, "-m", "medirl", *args(tmp_path, "--dataset", "eth_ucy", "--split", "eth",
                                                                "--method", "cv", "--data-mirror", str(MIRROR),
                                                                "--json", "--no-cache")],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["n_windows"] == 181
    assert abs(result["ade"] - CV_PROTOCOL["eth"].ade) <= 0.001 and abs(result["fde"] - CV_PROTOCOL["eth"].fde) <= 0.001


def test_errors_are_reported_without_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("MEDIRL_DATA_MIRROR", raising=False)
    with pytest.raises(SystemExit, match="dataset 'nope' not in"):
        main(args(tmp_path, "--dataset", "nope", "--split", "eth"))
    with pytest.raises(SystemExit, match="split 'mars' not defined for eth_ucy"):
        main(args(tmp_path, "--dataset", "eth_ucy", "--split", "mars"))
    rc = main(args(tmp_path, "--dataset", "eth_ucy", "--split", "eth", "--data-mirror", str(tmp_path / "none")))
    assert rc == 2 and "is not a folder" in capsys.readouterr().err


def test_parser_has_subcommands():
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args([])
    ns = parser.parse_args(["baseline", "--dataset", "eth_ucy", "--split", "eth"])
    assert ns.method == "cv" and ns.func.__name__ == "cmd_baseline"


def test_lattice_floor_prints_the_means_and_writes_the_per_window_errors(tmp_path, capsys):
    import numpy as np
    import pandas as pd
    import yaml

    sys.path.insert(0, str(REPO / "tests"))
    from factories import random_walkers
    from medirl.data.windows import SplitData

    walkers = random_walkers(6, seed=2)
    SplitData(train=walkers, val=walkers, test=walkers).save(tmp_path / "draw.npz")
    config = tmp_path / "config.yaml"
    config.write_text(yaml.safe_dump({"base": {"state_dims": ["x", "y"]},
                                      "ablations": {"fine": {"cell_scale": 0.5, "forward_moves": 3, "cells_forward": 30}}}))
    common = ["lattice-floor", "--windows", str(tmp_path / "draw.npz"), "--config", str(config), "--variant", "fine"]
    assert main([*common, "--out", str(tmp_path / "floor.csv")]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    per_window = pd.read_csv(tmp_path / "floor.csv")
    assert summary["n_windows"] == len(per_window) == 6 and summary["part"] == "val"
    for column in ("floor_ade", "floor_fde", "projection_ade", "projection_fde"):
        assert summary[column] == pytest.approx(per_window[column].mean())
    assert (per_window["floor_ade"] <= per_window["projection_ade"] + 1e-12).all()
    assert np.isfinite(per_window.drop(columns="window_id").to_numpy()).all()
    with pytest.raises(SystemExit, match="no ablation 'nope'"):
        main([*common[:-1], "nope"])


@needs_data
def test_a_changed_data_file_is_named_and_fetch_restores_only_it(tmp_path, capsys):
    from medirl.data import load_datasets
    from medirl.data.fetch import DataFetchError, verify_present
    import yaml

    fetch = ["fetch", "--config", str(REPO / "config" / "datasets.yaml"), "--data-dir", str(tmp_path / "data"),
             "--dataset", "thor_magni", "--data-mirror", str(MIRROR)]
    assert main(fetch) == 0
    ds = load_datasets(yaml.safe_load((REPO / "config" / "datasets.yaml").read_text())["datasets"])["thor_magni"]
    changed, other = (tmp_path / "data" / ds.root / f.path for f in ds.files[:2])
    other_mtime = other.stat().st_mtime_ns
    changed.write_bytes(changed.read_bytes() + b"\n")
    with pytest.raises(DataFetchError, match=rf"{changed}: sha256 .* restore it with `python -m medirl fetch "
                                             r"--dataset thor_magni"):
        verify_present(ds, tmp_path / "data", [f.path for f in ds.files])
    assert main(fetch) == 0  # the advised command
    verify_present(ds, tmp_path / "data", [f.path for f in ds.files])
    assert other.stat().st_mtime_ns == other_mtime  # the unchanged files are left alone


def test_forecast_names_an_invalid_model_record_or_a_truncated_windows_file(tmp_path, capsys):
    from factories import random_walkers
    from medirl.data.windows import SplitData

    w = random_walkers(4, seed=0)
    windows, model, record = tmp_path / "seed0.npz", tmp_path / "model.pt", tmp_path / "model.json"
    SplitData(train=w, val=w, test=w).save(windows)
    model.write_bytes(b"not read before the record")
    record.write_text('{"seed": 0,')
    assert main(["forecast", "--model", str(model), "--windows", str(windows)]) == 2
    err = capsys.readouterr().err
    assert f"{record}: not a readable model record" in err and "Traceback" not in err
    windows.write_bytes(windows.read_bytes()[:50])
    assert main(["forecast", "--model", str(model), "--windows", str(windows)]) == 2
    err = capsys.readouterr().err
    assert f"{windows}: cannot read the windows" in err and f"rm -rf {windows} && snakemake --cores 1 {windows}" in err


def _kept_tiny_run(tmp_path, seed: int, **settings):
    """Train a tiny variant (``settings`` over it) as a kept run in ``tmp_path/run``, with a windows
    file ``tmp_path/windows.npz`` whose test part is returned beside the training result."""
    import torch

    from factories import random_walkers, run_key
    from medirl.data.windows import SplitData
    from medirl.train import save_run, train_variant
    from medirl.variant import resolve_variant

    v = resolve_variant({"state_dims": ["x", "y"], "hidden_sizes": [16], "cells_forward": 10, "cells_back": 1,
                         "cells_side": 3, "epochs": 1, "oversample": 20, "kde_samples": 20,
                         **settings}, {}, "t")
    w = random_walkers(24, seed=0)
    result = train_variant(w, w.take(range(8)), v, run_key(seed=seed), torch.device("cpu"), progress=lambda m: None)
    save_run(result, tmp_path / "run", keep_weights=True)
    test = random_walkers(6, seed=1)
    SplitData(train=w, val=w, test=test).save(tmp_path / "windows.npz")
    return result, test


def test_forecast_works_from_what_training_alone_wrote(tmp_path, capsys):
    # No model job: a record without scoring fields, and no key the job script could have added.
    import torch

    from medirl.layout import MODEL_PT
    from medirl.scoring import score_run

    result, test = _kept_tiny_run(tmp_path, seed=2)
    out = tmp_path / "errors.csv"
    assert main(["forecast", "--model", str(tmp_path / "run" / MODEL_PT), "--windows", str(tmp_path / "windows.npz"),
                 "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["seed"] == 2 and printed["n_windows"] == 6  # the run's seed, from its record
    score_run(result.model, test, torch.device("cpu")).write_errors(tmp_path / "expected.csv")
    assert out.read_bytes() == (tmp_path / "expected.csv").read_bytes()


def test_forecast_set_changes_only_forecast_settings_and_names_a_bad_one(tmp_path, capsys):
    import dataclasses

    import torch

    from medirl.cli import with_forecast_settings
    from medirl.layout import MODEL_PT
    from medirl.scoring import score_run

    result, test = _kept_tiny_run(tmp_path, seed=1, timing="median")
    command = ["forecast", "--model", str(tmp_path / "run" / MODEL_PT), "--windows", str(tmp_path / "windows.npz")]
    out = tmp_path / "errors.csv"
    assert main([*command, "--out", str(out), "--set", "cv_blend=0.5", "--set", "oversample=40"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["set"] == ["cv_blend=0.5", "oversample=40"]
    # The same network scored as a variant with those two forecast settings, and nothing else changed.
    changed = dataclasses.replace(result.model.variant, predict=dataclasses.replace(
        result.model.variant.predict, cv_blend=0.5, oversample=40))
    expected = dataclasses.replace(result.model, record=dataclasses.replace(result.model.record, variant=changed))
    score_run(expected, test, torch.device("cpu")).write_errors(tmp_path / "expected.csv")
    assert out.read_bytes() == (tmp_path / "expected.csv").read_bytes()
    plain = tmp_path / "plain.csv"
    assert main([*command, "--out", str(plain)]) == 0
    assert plain.read_bytes() != out.read_bytes()
    assert with_forecast_settings(result.model, []) is result.model
    for bad, message in (("mirror=true", "--set mirror: not a forecast setting (the network was trained with it)"),
                         ("cv_blend=2", "--set.cv_blend: "), ("cv_blend", "--set 'cv_blend': expected KEY=VALUE"),
                         ("n_samples=5", "--set n_samples: 5, but the best-of-K columns (ade_best20, fde_best20) "
                                         "are for K = 20")):
        assert main([*command, "--set", bad]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, err


@needs_data
def test_a_sampled_baseline_reports_its_best_of_k(tmp_path, capsys):
    rc = main(args(tmp_path, "--dataset", "thor_magni", "--split", "scenario5", "--method", "cv_sampled",
                   "--data-mirror", str(MIRROR), "--json"))
    assert rc == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    cv = main(args(tmp_path, "--dataset", "thor_magni", "--split", "scenario5", "--method", "cv", "--json"))
    cv_result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert cv == 0 and "ade_best20" not in cv_result
    # Its deterministic forecast is constant velocity; its best-of-20 includes it, so it is no larger.
    assert result["ade"] == cv_result["ade"] and result["n_windows"] == 151
    assert 0 < result["ade_best20"] < result["ade"] and 0 < result["fde_best20"] < result["fde"]
