"""The per-window files -> tables aggregation (medirl.aggregate) on hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from medirl import aggregate
from medirl.stats import holm
from medirl.study import StatsConfig


def _frame(methods: dict[str, np.ndarray], seeds=(0, 1, 2), baselines=("cv",)) -> pd.DataFrame:
    rows = []
    for seed in seeds:
        for m, ade in methods.items():
            n = ade.shape[1]
            model = m not in baselines
            rows.append(pd.DataFrame({
                "dataset": "d", "split": "s", "subset": "full", "method": m, "seed": seed,
                "window_id": [f"w{i}" for i in range(n)], "ade": ade[seed], "fde": 2 * ade[seed],
                "nonlinear": np.arange(n) % 2 == 0, "ade_best20": ade[seed] / 2 if model else np.nan,
                "fde_best20": ade[seed] if model else np.nan, "ade_best20_raw": ade[seed] / 1.5 if model else np.nan,
                "fde_best20_raw": ade[seed] if model else np.nan, "kde_nll": 1.0 if model else np.nan,
                "accuracy": 0.5 if model else np.nan}))
    return pd.concat(rows, ignore_index=True)


def test_summary_table_paired_differences():
    rng = np.random.default_rng(0)
    base = rng.gamma(2.0, 0.3, (3, 300))
    pw = _frame({"original": base, "worse": base + 0.1 + rng.normal(0, 0.01, base.shape),
                 "same": base + rng.normal(0, 0.05, base.shape), "cv": base - 0.05})
    cfg = StatsConfig(n_boot=500, n_perm=500)
    s = aggregate.summary_table(pw, cfg)
    ade = s[s.metric == "ade"].set_index("method")
    assert ade.loc["worse", "vs_original_diff"] == pytest.approx(0.1, abs=0.005)
    assert ade.loc["worse", "vs_original_direction"] == "higher"
    assert ade.loc["cv", "vs_original_direction"] == "lower"
    assert ade.loc["cv", "vs_original_diff"] == pytest.approx(-0.05)
    assert ade.loc["same", "vs_original_direction"] == "inconclusive"
    assert ade.loc["worse", "vs_original_dz"] > 5 and ade.loc["worse", "vs_original_rank_biserial"] == 1.0
    assert ade.loc["worse", "vs_original_n_pairs"] == 900 and ade.loc["worse", "n_seeds"] == 3
    assert np.isnan(ade.loc["original", "vs_original_diff"])
    # Holm over the three methods compared with original.
    fam = ade.loc[["worse", "same", "cv"]]
    assert np.allclose(fam["vs_original_p_holm"], holm(fam["vs_original_p_wilcoxon"]))
    # Versus the cv anchor, the same machinery.
    assert ade.loc["original", "vs_cv_diff"] == pytest.approx(0.05)
    # Baselines have no best-of-20: NaN rows, and no comparison on that metric.
    b20 = s[s.metric == "ade_best20"].set_index("method")
    assert np.isnan(b20.loc["cv", "mean"]) and np.isnan(b20.loc["worse", "vs_cv_diff"])
    assert b20.loc["worse", "mean"] == pytest.approx(ade.loc["worse", "mean"] / 2)
    # Deterministic given the config seed.
    pd.testing.assert_frame_equal(s, aggregate.summary_table(pw, cfg))
    assert ade.loc["original", "ci_lo"] < ade.loc["original", "mean"] < ade.loc["original", "ci_hi"]


def test_summary_refuses_unpaired_windows():
    base = np.ones((3, 5))
    pw = _frame({"original": base, "cv": base})
    pw.loc[(pw.method == "cv") & (pw.seed == 1) & (pw.window_id == "w0"), "window_id"] = "other"
    with pytest.raises(ValueError, match=r"d/s/full, seed 1: .*different windows"):
        aggregate.summary_table(pw, StatsConfig(n_boot=100, n_perm=0))


def test_aggregate_metrics_and_file_checks(tmp_path):
    path = tmp_path / "eval" / "eth_ucy" / "eth" / "full" / "original" / "seed3.csv"
    path.parent.mkdir(parents=True)
    pd.DataFrame({"window_id": ["a", "b", "c", "d"], "ade": [1.0, 2.0, 3.0, 4.0], "fde": [2.0, 4, 6, 8],
                  "nonlinear": [1, 0, 1, 0], "ade_best20": [0.5] * 4, "fde_best20": [1.0] * 4,
                  "ade_best20_raw": [0.7] * 4, "fde_best20_raw": [1.2] * 4, "kde_nll": [1.0, 2.0, 3.0, 6.0],
                  "accuracy": [0.25, 0.5, 0.75, 1.0]}).to_csv(path, index=False)
    m = aggregate.aggregate_metrics(aggregate.load_per_window([path]), tmp_path / "metrics.csv")
    row = m.iloc[0]
    assert (row["dataset"], row["split"], row["subset"], row["method"], row["seed"]) == ("eth_ucy", "eth", "full", "original", 3)
    assert row["n_windows"] == 4 and row["ade"] == 2.5 and row["nl_ade"] == 2.0 and row["nl_fraction"] == 0.5
    assert row["accuracy"] == 0.625 and row["kde_nll"] == 3.0 and row["ade_best20_raw"] == 0.7
    assert list(pd.read_csv(tmp_path / "metrics.csv").columns) == list(aggregate.KEYS + ("scored_on",) + aggregate.METRIC_COLUMNS)
    assert row["scored_on"] == "test"
    assert aggregate.aggregate_metrics(aggregate.load_per_window([path]), scored_on={"full": "val"}).iloc[0]["scored_on"] == "val"

    bad = path.with_name("seed4.csv")
    bad.write_text("window_id,ade,fde,nonlinear,ade_best20,fde_best20,ade_best20_raw,fde_best20_raw,kde_nll,accuracy\n"
                   "a,1,2,0,,,,,,\nb,nan,2,0,,,,,,\n")
    with pytest.raises(ValueError, match=r"seed4.csv, line 3: ade must be a finite"):
        aggregate.read_eval_file(bad)
    bad.write_text("window_id,ade,fde,nonlinear,ade_best20,fde_best20,ade_best20_raw,fde_best20_raw,kde_nll,accuracy\n"
                   "a,1,2,0,0.5,1,,,,\nb,1,2,0,,1,,,,\n")
    with pytest.raises(ValueError, match=r"line 3: ade_best20 is blank here"):
        aggregate.read_eval_file(bad)
    with pytest.raises(ValueError, match="not an eval file path"):
        aggregate.parse_eval_path(tmp_path / "x.csv")


def test_stats_config_from_dict():
    cfg = StatsConfig.from_dict({"n_boot": 500, "references": ["original"]})
    assert cfg.n_boot == 500 and cfg.references == ("original",)
    with pytest.raises(ValueError, match=r"stats\.nboot: unknown key"):
        StatsConfig.from_dict({"nboot": 5})
    with pytest.raises(ValueError, match=r"stats\.n_boot: expected an integer"):
        StatsConfig.from_dict({"n_boot": 2.5})
    with pytest.raises(ValueError, match=r"stats\.n_boot: must be >= 100"):
        StatsConfig.from_dict({"n_boot": 10})


def _metrics_rows(values: dict) -> pd.DataFrame:
    """metrics.csv-shaped rows: (split, method, seed) -> ade (fde = 2 ade, best-of-20 = ade / 2)."""
    rows = [{"dataset": "d", "split": sp, "subset": "sub", "method": m, "seed": seed, "scored_on": "val",
             "ade": a, "fde": 2 * a, "ade_best20": a / 2, "fde_best20": a, "ade_best20_raw": 0.6 * a,
             "fde_best20_raw": 1.2 * a, "kde_nll": a - 1} for (sp, m, seed), a in values.items()]
    return pd.DataFrame(rows)


def test_split_table_seed_mean_and_spread_hand_computed():
    metrics = _metrics_rows({("s1", "m", 0): 1.0, ("s1", "m", 1): 3.0, ("s2", "m", 0): 2.0, ("s2", "m", 1): 6.0,
                             ("s1", "cv", 0): 1.0})
    t = aggregate.split_table(metrics).set_index(["method", "split"])
    s1 = t.loc[("m", "s1")]
    assert s1["n_seeds"] == 2 and s1["ade"] == 2.0 and s1["ade_sd"] == pytest.approx(np.sqrt(2.0))
    assert s1["fde"] == 4.0 and s1["fde_sd"] == pytest.approx(2 * np.sqrt(2.0)) and s1["scored_on"] == "val"
    # per seed over the two splits: seed 0 -> 1.5, seed 1 -> 4.5; mean 3.0, sd sqrt(4.5)
    mean = t.loc[("m", "mean")]
    assert mean["ade"] == 3.0 and mean["ade_sd"] == pytest.approx(np.sqrt(4.5))
    # every sampled column of metrics.csv is there too: raw best-of-20 and KDE-NLL
    assert mean["ade_best20_raw"] == pytest.approx(1.8) and mean["fde_best20_raw"] == pytest.approx(3.6)
    assert mean["kde_nll"] == 2.0 and mean["kde_nll_sd"] == pytest.approx(np.sqrt(4.5))
    assert math.isnan(t.loc[("cv", "s1")]["ade_sd"])           # one seed: no spread
    assert ("cv", "mean") not in t.index                       # cv ran on one of the two splits only
