"""Markdown tables of splits.csv and hypotheses.csv (README and closing-note tables)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from medirl import aggregate
from medirl.report.markdown import CELL_TITLES, hypotheses_markdown, main, split_markdown


def _metrics() -> pd.DataFrame:
    rows = []
    for split, base in (("eth", 1.0), ("hotel", 0.3)):
        for seed, shift in ((0, 0.0), (1, 0.02)):
            for method, m in (("cv", 0.0), ("original", 0.1)):
                a = base + m + (shift if method == "original" else 0.0)
                rows.append({"dataset": "eth_ucy", "split": split, "subset": "benchmark", "scored_on": "test",
                             "method": method, "seed": seed, "ade": a, "fde": 2 * a,
                             "ade_best20": math.nan if method == "cv" else a / 2,
                             "fde_best20": math.nan if method == "cv" else a,
                             "ade_best20_raw": math.nan if method == "cv" else 0.8 * a,
                             "fde_best20_raw": math.nan if method == "cv" else 1.6 * a,
                             "kde_nll": math.nan if method == "cv" else a})
    return pd.DataFrame(rows)


def test_split_markdown_cells_are_seed_mean_and_spread():
    table = split_markdown(aggregate.split_table(_metrics()), "eth_ucy", "benchmark")
    lines = table.splitlines()
    assert lines[0] == "| method | eth | hotel | mean |"
    # cv is the same on both seeds: its spread is 0; original moves by 0.02 between seeds.
    assert "| cv | 1.000 ± 0.000 / 2.000 ± 0.000 | 0.300 ± 0.000 / 0.600 ± 0.000 | 0.650 ± 0.000 / 1.300 ± 0.000 |" in lines
    assert lines[3].startswith("| original | 1.110 ± 0.014 / 2.220 ± 0.028 |")
    best = split_markdown(aggregate.split_table(_metrics()), "eth_ucy", "benchmark", cell="best20")
    assert "| cv |" not in best and "| original | 0.555 ± 0.007 / 1.110 ± 0.014 |" in best
    raw = split_markdown(aggregate.split_table(_metrics()), "eth_ucy", "benchmark", cell="best20_raw")
    assert "| cv |" not in raw and "| original | 0.888 ± 0.011 / 1.776 ± 0.023 |" in raw
    with pytest.raises(ValueError, match="no rows for dataset 'eth_ucy', subset 'nosuch'"):
        split_markdown(aggregate.split_table(_metrics()), "eth_ucy", "nosuch")


def test_hypotheses_markdown_states_the_verdict_and_the_detectable_effect():
    hyp = pd.DataFrame([{"variant": "mse_loss", "expected": "higher", "dataset": "eth_ucy", "split": "eth",
                         "diff": 0.05, "diff_lo": 0.01, "diff_hi": 0.09, "mde80": 0.057, "verdict": "held"},
                        {"variant": "mse_loss", "expected": "higher", "dataset": "eth_ucy", "split": "hotel",
                         "diff": math.nan, "diff_lo": math.nan, "diff_hi": math.nan, "mde80": math.nan,
                         "verdict": "not run"}])
    table = hypotheses_markdown(hyp)
    assert "| mse_loss (higher) | held: +0.050 [+0.010, +0.090], detectable 0.057 | not run |" in table


def test_main_prints_every_kind_of_cell_and_the_hypotheses(tmp_path, capsys):
    path = tmp_path / "splits.csv"
    aggregate.split_table(_metrics(), out_csv=path)
    assert main(["--splits", str(path), "--hypotheses", str(tmp_path / "absent.csv")]) == 0
    out = capsys.readouterr().out
    for title in CELL_TITLES.values():
        assert f"### eth_ucy, subset benchmark (scored on test): {title}\n" in out, title
    assert "| original | 1.110 ± 0.014 |" in out  # the KDE-NLL cell: one number
    assert "### Hypotheses" not in out
    hyp = tmp_path / "hypotheses.csv"
    pd.DataFrame([{"variant": "mse_loss", "expected": "higher", "dataset": "eth_ucy", "split": "eth", "diff": 0.05,
                   "diff_lo": 0.01, "diff_hi": 0.09, "mde80": 0.057, "verdict": "held"}]).to_csv(hyp, index=False)
    assert main(["--splits", str(path), "--hypotheses", str(hyp), "--cell", "deterministic"]) == 0
    out = capsys.readouterr().out
    assert out.count("### eth_ucy") == 1 and "### Hypotheses" in out and "| mse_loss (higher) | held:" in out


def test_main_prints_the_conditions_tables_with_the_windows_per_bin(tmp_path, capsys):
    splits = tmp_path / "splits.csv"
    aggregate.split_table(_metrics(), out_csv=splits)
    conditions = tmp_path / "conditions.csv"
    pd.DataFrame([{"dataset": "eth_ucy", "split": "all", "method": m, "factor": "density", "bin": b, "n_windows": n,
                   "ade": ade, "fde": 2 * ade}
                  for m, shift in (("cv", 0.0), ("extended", -0.1)) for b, n, ade in (("0", 7, 0.5), ("6+", 3, 0.9))
                  for ade in [ade + shift]]).to_csv(conditions, index=False)
    assert main(["--splits", str(splits), "--cell", "deterministic", "--hypotheses", str(tmp_path / "no.csv"),
                 "--conditions", str(conditions)]) == 0
    out = capsys.readouterr().out
    assert "### eth_ucy, where methods win and lose: density" in out
    assert "| method | 0 | 6+ |\n|---|---|---|\n| windows | 7 | 3 |\n| cv | 0.500 / 1.000 | 0.900 / 1.800 |" in out
    assert "| extended | 0.400 / 0.800 | 0.800 / 1.600 |" in out
