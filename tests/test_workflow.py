"""The Snakemake workflow: config validation, the study grid, and the quick study end to end.

Fast tests parse the workflow with dry runs (a few seconds each). The ``e2e`` tests
share one real run of ``config/quick.yaml`` (the ``quick_study`` fixture in
conftest.py, a few minutes on 2 cores) and check what a user gets: the tables
with every expected row and finite numbers, the HTML report, Snakemake's own
``--report``, and that a rerun does nothing while a new ablation adds only its jobs.
"""

from __future__ import annotations

import copy
import math
import re
import sys
import zipfile
from dataclasses import astuple
from pathlib import Path

import pandas as pd
import pytest
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from conftest import REPO, copy_workflow, load_config, snakemake
from medirl.study import BASELINES, Study

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
METRICS_COLUMNS = ["dataset", "split", "subset", "method", "seed", "n_windows", "ade", "fde", "nl_ade",
                   "nl_fraction", "ade_best20", "fde_best20", "accuracy"]


def expected_grid(config: dict) -> dict[str, list[tuple]]:
    """Every job the config should produce, per rule, as its sorted wildcard values (from ``Study``)."""
    study = Study.from_config(config)
    runs = sorted((r.dataset, r.split, r.subset, r.method, str(r.seed)) for r in study.model_runs())
    return {
        "fetch_data": [(d,) for d in sorted(study.dataset_names)],
        "prepare_windows": sorted(study.splits),
        "baseline": sorted((c.dataset, c.split, c.subset, str(c.seed)) for c in study.cells()),
        "train": runs,
        "evaluate": runs,
        "aggregate": [()],
        "report": [()],
        "all": [()],
    }


def planned_jobs(output: str) -> dict[str, list[tuple]]:
    """Rule -> sorted wildcard values of every job in a dry run's job list."""
    jobs: dict[str, list[tuple]] = {}
    rule = None
    for line in output.splitlines():
        m = re.fullmatch(r"(?:local)?rule (\w+):", line.strip())
        if m:
            rule = m.group(1)
            jobs.setdefault(rule, []).append(())
        elif rule and line.strip().startswith("wildcards:"):
            jobs[rule][-1] = tuple(kv.split("=", 1)[1] for kv in line.split(":", 1)[1].strip().split(", "))
    return {r: sorted(j) for r, j in jobs.items()}


def job_counts(output: str) -> dict[str, int]:
    """Rule -> job count from the 'Job stats' table of a dry run."""
    table = output.split("Job stats:", 1)[1]
    counts = {}
    for line in table.splitlines():
        m = re.fullmatch(r"(\w+)\s+(\d+)", line.strip())
        if m and m.group(1) != "total":
            counts[m.group(1)] = int(m.group(2))
        if line.startswith("total"):
            break
    return counts


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A working copy for dry runs (nothing is written into the repository)."""
    return copy_workflow(tmp_path_factory.mktemp("dry_run"))


# ----------------------------------------------------------------- config schema


@pytest.mark.parametrize("overlays", [(), ("config/quick.yaml",), ("config/full.yaml",)])
def test_shipped_configs_satisfy_the_schema(overlays):
    validate(load_config(*overlays), str(SCHEMA))


@pytest.mark.parametrize(
    "path, value, key",
    [
        (("seed",), [0], "seed"),                                        # top-level typo (seeds)
        (("base", "hiden_sizes"), [64], "hiden_sizes"),                  # variant setting typo
        (("ablations", "no_discount", "gama"), 1.0, "gama"),             # typo inside an ablation
        (("subsets", "seed_scale", "trian"), 5, "trian"),                # typo inside a subset
        (("stats", "nboot"), 100, "nboot"),
        (("report", "headline"), "full", "headline"),
        (("datasets", "thor_magni", "format", "unt"), "m", "unt"),       # typo inside a dataset entry
        (("base", "activation"), "tanh", "tanh"),                        # bad enumerated value
    ],
)
def test_unknown_keys_and_bad_values_are_schema_errors(path, value, key):
    config = copy.deepcopy(load_config())
    node = config
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    with pytest.raises(WorkflowError) as err:
        validate(config, str(SCHEMA))
    # The jsonschema verdict line names the offending key or value.
    verdict = next(line for line in str(err.value).splitlines() if line.startswith("ValidationError:"))
    assert repr(key) in verdict, verdict


def test_workflow_rejects_a_typo_before_running_anything(workdir):
    bad = workdir / "typo.yaml"
    bad.write_text("base:\n  learning_rat: 0.01\n")
    done = snakemake(workdir, "-n", "--configfile", "config/quick.yaml", str(bad), timeout=120)
    assert done.returncode != 0
    assert "learning_rat" in done.stdout + done.stderr


# ------------------------------------------------------------------ study grid


@pytest.mark.parametrize("overlays", [(), ("config/quick.yaml",), ("config/full.yaml",)])
def test_dry_run_schedules_exactly_the_grid(workdir, overlays):
    args = [a for o in overlays for a in ("--configfile", o)]
    done = snakemake(workdir, "-n", *args, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert planned_jobs(done.stdout + done.stderr) == expected_grid(load_config(*overlays))


def test_a_baseline_name_as_ablation_stops_the_dry_run(workdir):
    bad = workdir / "baseline_name.yaml"
    bad.write_text(f"ablations:\n  {next(iter(BASELINES))}: {{}}\n")
    done = snakemake(workdir, "-n", "--configfile", "config/quick.yaml", str(bad), timeout=120)
    assert done.returncode != 0
    assert f"ablations.{next(iter(BASELINES))}: the name is taken by a baseline" in done.stdout + done.stderr


def test_default_study_leaves_out_only_the_void_ablation_on_eth_ucy():
    grid = expected_grid(load_config())
    eth_variants = {v for d, _, _, v, _ in grid["train"] if d == "eth_ucy"}
    thor_variants = {v for d, _, _, v, _ in grid["train"] if d == "thor_magni"}
    assert thor_variants == set(load_config()["ablations"])
    # Without z, removing z gives the original model itself: not applicable there.
    assert eth_variants == set(load_config()["ablations"]) - {"no_state_dim"}


def test_mock_snakemake_gives_the_rule_its_job(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # mock_snakemake changes directory; restored after the test
    sys.path.insert(0, str(REPO / "workflow" / "scripts"))
    try:
        from _helpers import mock_snakemake
    finally:
        sys.path.pop(0)
    wd = copy_workflow(tmp_path / "wd")
    job = mock_snakemake("train", configfiles=[str(wd / "config/quick.yaml")], workdir=wd,
                         dataset="thor_magni", split="scenario5", subset="tiny", variant="no_discount", seed=0)
    run = wd / "results/train/thor_magni/scenario5/tiny/no_discount/seed0"
    assert [Path(p) for p in job.output] == [run / "model.pt", run / "model.json", run / "losses.csv"]
    assert Path(job.input.windows) == wd / "resources/windows/thor_magni/scenario5.npz"
    config = load_config("config/quick.yaml")
    assert job.params.settings == {**config["base"], "gamma": 1.0}
    assert job.params.subset == config["subsets"]["tiny"]
    with pytest.raises(ValueError, match="takes wildcards"):
        mock_snakemake("train", workdir=wd, dataset="thor_magni")


# ------------------------------------------------------------- quick study, e2e


def expected_methods(config: dict) -> set[tuple]:
    """(dataset, split, subset, method, seed) of every run with per-window errors."""
    return {astuple(run) for run in Study.from_config(config).runs()}


@pytest.mark.e2e
def test_quick_study_tables_have_every_row_with_finite_numbers(quick_study):
    config = load_config("config/quick.yaml")
    metrics = pd.read_csv(quick_study.workdir / "results/tables/metrics.csv")
    assert list(metrics.columns) == METRICS_COLUMNS
    keys = set(metrics[["dataset", "split", "subset", "method", "seed"]].itertuples(index=False, name=None))
    assert keys == expected_methods(config)
    assert len(keys) == len(metrics)
    always = ["n_windows", "ade", "fde", "nl_fraction"]
    assert metrics[always].map(math.isfinite).all().all(), metrics[always]
    test_size = config["subsets"]["tiny"]["test"]
    assert (metrics["n_windows"] == test_size).all()  # both quick splits have more test windows
    models = metrics[~metrics["method"].isin(BASELINES)]
    learned = ["ade_best20", "fde_best20", "accuracy"]
    assert models[learned].map(math.isfinite).all().all(), models[learned]
    assert metrics[metrics["method"].isin(BASELINES)][learned].isna().all().all()
    # Baselines anchor every (split, subset, seed) that has a model row.
    for (d, s, sub, seed), block in metrics.groupby(["dataset", "split", "subset", "seed"]):
        assert set(BASELINES) <= set(block["method"]), (d, s, sub, seed)
        # Every method of a cell was scored on the same number of windows.
        assert block["n_windows"].nunique() == 1

    summary = pd.read_csv(quick_study.workdir / "results/tables/summary.csv")
    assert set(summary["method"]) == set(metrics["method"])
    assert summary["mean"].notna().any()


@pytest.mark.e2e
def test_quick_study_writes_the_html_report(quick_study):
    html = (quick_study.workdir / "results/report.html").read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html")
    assert "data:image/png;base64," in html  # figures embedded: one self-contained file
    for variant in load_config("config/quick.yaml")["ablations"]:
        assert variant in html or variant.replace("_", " ") in html.lower(), variant


@pytest.mark.e2e
def test_rerun_does_nothing_and_a_new_ablation_adds_only_its_jobs(quick_study):
    wd = quick_study.workdir
    again = snakemake(wd, "-n", "--configfile", "config/quick.yaml", timeout=120)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "Nothing to be done" in again.stdout + again.stderr

    extra = wd / "extra_ablation.yaml"
    extra.write_text("ablations:\n  high_lr: {learning_rate: 0.01}\n")
    done = snakemake(wd, "-n", "--quiet", "rules", "--configfile", "config/quick.yaml", str(extra), timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    n_splits = sum(len(v) for v in load_config("config/quick.yaml")["splits"].values())
    assert job_counts(done.stdout) == {"train": n_splits, "evaluate": n_splits, "aggregate": 1, "report": 1,
                                       "all": 1}


@pytest.mark.e2e
def test_snakemake_report_bundles_the_registered_outputs(quick_study):
    wd = quick_study.workdir
    zpath = wd / "results/snakemake_report.zip"
    done = snakemake(wd, "--configfile", "config/quick.yaml", "--report", str(zpath), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    names = {Path(n).name for n in zipfile.ZipFile(zpath).namelist()}
    assert {"metrics.csv", "summary.csv", "report.html", "loss_all.png", "diff_vs_cv.png"} <= names
