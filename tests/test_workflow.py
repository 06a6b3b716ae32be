"""The Snakemake workflow: config validation, the study grid, and the quick study end to end.

Fast tests parse the workflow with dry runs (a few seconds each). The ``e2e`` tests
share one real run of ``config/quick.yaml`` (the ``quick_study`` fixture in
conftest.py, a few minutes on 2 cores) and check what a user gets: the tables
with every expected row and finite numbers, the HTML report, Snakemake's own
``--report``, and that a rerun does nothing while a new ablation adds only its jobs.
"""

from __future__ import annotations

import copy
import json
import math
import re
import shutil
import struct
import subprocess
import sys
import zipfile
from dataclasses import astuple
from pathlib import Path

import pandas as pd
import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from conftest import REPO, SHIPPED_OVERLAYS, copy_workflow, load_config, snakemake
from medirl.data.windows import SplitData
from medirl.record import read_record
from medirl.study import BASELINES, Study

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
METRICS_COLUMNS = ["dataset", "split", "subset", "method", "seed", "scored_on", "n_windows", "ade", "fde", "nl_ade",
                   "nl_fraction", "ade_best20", "fde_best20", "ade_best20_raw", "fde_best20_raw", "kde_nll", "accuracy"]
SAMPLED = ["ade_best20", "fde_best20", "ade_best20_raw", "fde_best20_raw", "kde_nll"]


def expected_grid(config: dict) -> dict[str, list[tuple]]:
    """Every job the config should produce, per rule, as its sorted wildcard values (from ``Study``)."""
    study = Study.from_config(config)
    kept = set(study.kept_runs())
    cells = sorted((c.dataset, c.split, c.subset, str(c.seed)) for c in study.cells())
    grid = {
        "fetch_data": [(d,) for d in sorted(study.dataset_names)],
        "prepare_windows": sorted(study.splits),
        "draw": cells,
        "baseline": sorted((r.dataset, r.split, r.subset, r.method, str(r.seed)) for r in study.baseline_runs()),
        "model": sorted(astuple(job) for job in study.model_jobs()),
        "aggregate": [()],
        "scene_figures": [()] * any(r.split == config["report"].get("scene_figure_split")
                                    and r.method == (config["report"].get("scene_figure_variant") or study.reference)
                                    for r in kept),
        "report": [()],
        "all": [()],
    }
    return {rule: jobs for rule, jobs in grid.items() if jobs}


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
        (("baselines", "cvm_s", "heading_sd"), 10, "heading_sd"),        # typo inside a baseline entry
        (("baselines", "cv", "kind"), "kalman", "kalman"),               # unknown baseline kind
        (("seeds",), [0, 2**64], 2**64),                                 # a seed no generator takes
        (("subset_seeds", "benchmark"), [2**32], 2**32),
        (("ablations", "extended", "cv_blend"), "fitt", "fitt"),         # a number in [0, 1] or fit
        (("ablations", "extended", "cv_blend"), 1.5, 1.5),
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


def test_a_parameter_of_another_kind_is_a_schema_error():
    config = copy.deepcopy(load_config())
    config["baselines"]["linear"]["heading_sd_deg"] = 10.0  # only cvm_s takes it
    with pytest.raises(WorkflowError):
        validate(config, str(SCHEMA))


def test_workflow_rejects_a_typo_before_running_anything(workdir):
    bad = workdir / "typo.yaml"
    bad.write_text("base:\n  learning_rat: 0.01\n")
    done = snakemake(workdir, "-n", "--configfile", "config/quick.yaml", str(bad), timeout=120)
    assert done.returncode != 0
    assert "learning_rat" in done.stdout + done.stderr


def test_a_device_this_machine_lacks_stops_the_run_before_any_job(tmp_path):
    # cuda:99: unavailable without CUDA, and more GPUs than a machine with CUDA has.
    wd = copy_workflow(tmp_path / "copy")
    done = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", "--config", "device=cuda:99", timeout=300)
    assert done.returncode != 0
    assert "device: 'cuda:99' requested but" in done.stdout + done.stderr, done.stderr[-3000:]
    assert not (wd / "resources").exists() and not (wd / "logs").exists()  # no job started


# ------------------------------------------------------------------ study grid


@pytest.mark.parametrize("overlays", SHIPPED_OVERLAYS)
def test_dry_run_schedules_exactly_the_grid(workdir, overlays):
    """Each shipped config passes the schema and the startup checks (the Snakefile runs both before
    planning) and plans exactly the grid the study describes."""
    # One --configfile with every overlay: a repeated flag keeps only its last value.
    args = ["--configfile", *overlays] if overlays else []
    done = snakemake(workdir, "-n", *args, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert planned_jobs(done.stdout + done.stderr) == expected_grid(load_config(*overlays))


def test_a_baseline_name_as_ablation_stops_the_dry_run(workdir):
    bad = workdir / "baseline_name.yaml"
    bad.write_text(f"ablations:\n  {next(iter(BASELINES))}: {{}}\n")
    done = snakemake(workdir, "-n", "--configfile", "config/quick.yaml", str(bad), timeout=120)
    assert done.returncode != 0
    assert f"ablations.{next(iter(BASELINES))}: the name is taken by a baseline" in done.stdout + done.stderr


@pytest.mark.parametrize("overlay, key", [
    ("report:\n  benchmark_subset: nosuch\n", "report.benchmark_subset"),
    ("report:\n  scene_figure_variant: nosuch\n", "report.scene_figure_variant"),
    ("stats:\n  references: [cv]\n", "stats.references"),
    ("ablations:\n  big: {cells_forward: 300, cells_side: 150}\n", "ablations.big: a model job"),
    ("report:\n  benchmark_dataset: eth_ucy\nsplits:\n  eth_ucy: []\n", "report.benchmark_dataset"),
])
def test_a_broken_cross_reference_stops_the_dry_run_naming_its_key(workdir, overlay, key):
    bad = workdir / "broken_reference.yaml"
    bad.write_text(overlay)
    done = snakemake(workdir, "-n", "--configfile", "config/quick.yaml", str(bad), timeout=120)
    assert done.returncode != 0
    assert key in done.stdout + done.stderr
    assert "Job stats" not in done.stdout + done.stderr  # refused before any job was planned


def test_snakemake_lint_finds_nothing(workdir):
    done = snakemake(workdir, "--lint", timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode == 0 and "Lints for" not in out, out[-3000:]
    assert "your workflow is in a good condition" in out


def test_default_study_leaves_out_only_the_void_ablations():
    jobs = expected_grid(load_config())["model"]
    eth_variants = {v for d, _, _, v in jobs if d == "eth_ucy"}
    thor_variants = {v for d, _, _, v in jobs if d == "thor_magni"}
    # Without scene maps, removing the scene channels removes nothing: not applicable on THOR-MAGNI.
    assert thor_variants == set(load_config()["ablations"]) - {"extended_no_scene"}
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
    quick = [str(wd / "config/quick.yaml")]
    job = mock_snakemake("model", configfiles=quick, workdir=wd,
                         dataset="thor_magni", split="scenario5", subset="tiny", variant="no_discount")
    # A model job's outputs are its two folders; its runs' files (RunKey paths) are inside.
    assert [Path(p) for p in job.output] == [wd / "results/eval/thor_magni/scenario5/tiny/no_discount",
                                             wd / "results/train/thor_magni/scenario5/tiny/no_discount"]
    assert [Path(p) for p in job.input.draws] == [wd / "resources/draws/thor_magni/scenario5/tiny/seed0.npz"]
    config = load_config("config/quick.yaml")
    assert job.params.settings == {**config["base"], "gamma": 1.0}
    assert job.params.seeds == [0] and job.params.keep == []
    kept = mock_snakemake("model", configfiles=quick, workdir=wd,
                          dataset="thor_magni", split="scenario5", subset="tiny", variant="original")
    assert kept.params.keep == [0]  # keep_models: original, seed 0, subset tiny
    draw = mock_snakemake("draw", configfiles=quick, workdir=wd, dataset="eth_ucy", split="zara1", subset="tiny",
                          seed=0)
    assert Path(draw.input.windows) == wd / "resources/windows/eth_ucy/zara1.npz"
    assert draw.params.subset == config["subsets"]["tiny"]
    with pytest.raises(ValueError, match="takes wildcards"):
        mock_snakemake("model", workdir=wd, dataset="thor_magni")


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
    # tiny draws 12 test windows; tiny_all (test: null) scores every test window of the split.
    sizes = metrics.groupby(["dataset", "split", "subset"])["n_windows"].unique().map(list).to_dict()
    full = {s: len(SplitData.load(quick_study.workdir / f"resources/windows/{d}/{s}.npz").test)
            for d, s in Study.from_config(config).splits}
    drawn = {"tiny": config["subsets"]["tiny"]["test"], "tiny_val": config["subsets"]["tiny_val"]["val"]}
    assert sizes == {(d, s, sub): [drawn.get(sub, full[s])] for d, s, sub in sizes}
    assert {sub for _, _, sub in sizes} == {"tiny", "tiny_all", "tiny_val"} and full["zara1"] == 2253
    # subset_variants: only the listed variants run on tiny_all (the baselines everywhere).
    on_all = set(metrics.loc[metrics["subset"] == "tiny_all", "method"])
    assert on_all == set(config["subset_variants"]["tiny_all"]) | set(BASELINES)
    models = metrics[~metrics["method"].isin(BASELINES)]
    learned = SAMPLED + ["accuracy"]
    assert models[learned].map(math.isfinite).all().all(), models[learned]
    # Deterministic baselines have no samples and no lattice; sampled ones (cv_sampled, cvm_s) have
    # best-of-K (clustered and raw) and KDE-NLL columns but no move accuracy.
    sampled = [name for name, b in BASELINES.items() if b.sampled]
    deterministic = metrics[metrics["method"].isin(set(BASELINES) - set(sampled))]
    assert deterministic[learned].isna().all().all()
    stochastic = metrics[metrics["method"].isin(sampled)]
    assert set(stochastic["method"]) == {"cv_sampled", "cvm_s"}
    assert stochastic[SAMPLED].map(math.isfinite).all().all()
    assert stochastic["accuracy"].isna().all()
    clustered = stochastic[stochastic["method"] == "cv_sampled"]  # the shared K-means reduction keeps CV as one of the K
    assert (clustered["ade_best20"] <= clustered["ade"] + 1e-12).all()
    raw = stochastic[stochastic["method"] == "cvm_s"]  # CVM-S's K are its raw draws
    assert (raw["ade_best20"] == raw["ade_best20_raw"]).all()
    # Baselines anchor every (split, subset, seed) that has a model row.
    for (d, s, sub, seed), block in metrics.groupby(["dataset", "split", "subset", "seed"]):
        assert set(BASELINES) <= set(block["method"]), (d, s, sub, seed)
        # Every method of a cell was scored on the same number of windows.
        assert block["n_windows"].nunique() == 1

    summary = pd.read_csv(quick_study.workdir / "results/tables/summary.csv")
    assert set(summary["method"]) == set(metrics["method"])
    assert summary["mean"].notna().any()


@pytest.mark.e2e
def test_a_subset_scored_on_val_never_forecasts_or_scores_a_test_window(quick_study):
    """tiny_val (score_on: val): every method's per-window file holds validation windows of the
    split only, its draw holds no test window at all, and metrics.csv says which windows were scored."""
    wd = quick_study.workdir
    study = Study.from_config(load_config("config/quick.yaml"))
    runs = [r for r in study.runs() if r.subset == "tiny_val"]
    assert {r.method for r in runs} == {"original"} | set(BASELINES)
    for run in runs:
        split = SplitData.load(wd / f"resources/windows/{run.dataset}/{run.split}.npz")
        scored = set(pd.read_csv(wd / run.eval_csv(), dtype={"window_id": str})["window_id"])
        assert scored and scored <= set(split.val.window_id), run
        assert not scored & set(split.test.window_id), run
        draw = SplitData.load(wd / run.cell().draw_npz())
        assert not {w for _, part in draw.items() for w in part.window_id} & set(split.test.window_id), run
    metrics = pd.read_csv(wd / "results/tables/metrics.csv")
    assert dict(metrics.groupby("subset")["scored_on"].unique().map(list)) == {
        "tiny": ["test"], "tiny_all": ["test"], "tiny_val": ["val"]}
    summary = pd.read_csv(wd / "results/tables/summary.csv")
    assert set(summary.loc[summary["subset"] == "tiny_val", "scored_on"]) == {"val"}
    splits = pd.read_csv(wd / "results/tables/splits.csv")
    assert set(splits.loc[splits["subset"] == "tiny_val", "scored_on"]) == {"val"}


@pytest.mark.e2e
def test_quick_study_writes_the_html_report(quick_study):
    html = (quick_study.workdir / "results/report.html").read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html")
    assert "data:image/png;base64," in html  # figures embedded: one self-contained file
    assert ">Forecasts over the scene</h2>" in html and "reference frame" in html  # the scene figures, drawn
    # One results section per variant that ran (the page also embeds the config, so a bare
    # name in the HTML would prove nothing).
    sections = re.findall(r'id="variant-([A-Za-z0-9_]+)"', html)
    ran = Study.from_config(load_config("config/quick.yaml")).run_variants
    assert sorted(sections) == sorted(ran) and len(ran) == 14 and sections[0] == "original", sections
    # The extension's ablation ran: its section pairs each entry with extended on every split.
    parts = pd.read_csv(quick_study.workdir / "results/report/parts.csv")
    assert '<h2 id="parts">' in html and set(parts["variant"]) == set(Study.from_config(
        load_config("config/quick.yaml")).parents)
    readings = parts[parts["reading"] != "not applicable"].set_index(["variant", "metric"])["reading"]
    assert set(readings) <= {"lower", "higher", "inconclusive", "identical"}
    # K-means of the draws acts on best-of-20 only: the deterministic forecast and the KDE are the same.
    assert set(readings.loc[("extended_no_clustering", "ade")]) == set(readings.loc[("extended_no_clustering",
                                                                                       "kde_nll")]) == {"identical"}
    # extended fitted its blend weight on each run's validation windows, and the page shows it.
    fitted = pd.read_csv(quick_study.workdir / "results/report/fitted_blend.csv")
    assert set(fitted[fitted["method"] == "extended"]["split"]) == {"zara1", "scenario5"}
    assert "Fitted cv_blend, subset tiny:" in html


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
    # The new variant runs on tiny only: subset_variants lists the variants of tiny_all.
    assert job_counts(done.stdout) == {"model": n_splits, "aggregate": 1, "report": 1, "all": 1}

    # A split added to a dataset (not run) re-cuts no window of the others: nothing to do.
    extra.write_text("datasets:\n  eth_ucy:\n    splits:\n"
                     "      extra_loso: {kind: leave_out, test_scenes: [biwi_eth], val_scenes: [biwi_hotel]}\n")
    done = snakemake(wd, "-n", "--configfile", "config/quick.yaml", str(extra), timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Nothing to be done" in done.stdout + done.stderr

    extra.write_text("baselines:\n  cvm_s_10: {kind: cvm_s, heading_sd_deg: 10}\n")
    done = snakemake(wd, "-n", "--configfile", "config/quick.yaml", str(extra), timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    planned = planned_jobs(done.stdout + done.stderr)
    cells = Study.from_config(load_config("config/quick.yaml")).cells()
    # One job per cell for the new entry, none for the baselines or models already run; the scene
    # figures again, since they draw every sampled baseline of the study beside the model.
    assert planned == {"baseline": sorted((c.dataset, c.split, c.subset, "cvm_s_10", str(c.seed)) for c in cells),
                       "scene_figures": [()], "aggregate": [()], "report": [()], "all": [()]}


def _flip_inside(path: Path, member: str) -> None:
    """Flip one byte in the middle of ``member``'s compressed data in the ``.npz`` file ``path``
    (the zip directory stays sound: only the member's CRC tells)."""
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(member)
    data = bytearray(path.read_bytes())
    name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26:info.header_offset + 30])
    data[info.header_offset + 30 + name_len + extra_len + info.compress_size // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def _follow_rebuild_advice(wd: Path, out: str, study_env: dict) -> list[str]:
    """Run the command the refusal ``out`` gives (``rm -rf FILES && snakemake --cores 1 FILES``, with
    the study's --configfile); returns the files it rebuilt."""
    match = re.search(r"`rm -rf ([^`&]+) && snakemake --cores 1 ([^`]+)`", out)
    assert match and match.group(1).split() == match.group(2).split(), out[-3000:]
    files = match.group(1).split()
    for f in files:
        shutil.rmtree(wd / f) if (wd / f).is_dir() else (wd / f).unlink()
    done = snakemake(wd, "--cores", "1", *files, "--configfile", "config/quick.yaml", env=study_env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return files


def _nothing_to_do(wd: Path, study_env: dict) -> bool:
    again = snakemake(wd, "-n", "--configfile", "config/quick.yaml", env=study_env, timeout=120)
    assert again.returncode == 0, again.stderr[-3000:]
    return "Nothing to be done" in again.stdout + again.stderr


@pytest.mark.e2e
def test_a_damaged_or_misplaced_window_file_stops_the_run_and_its_rebuild_command_restores_it(quick_study, tmp_path,
                                                                                             study_env):
    wd = tmp_path / "copy"
    shutil.copytree(quick_study.workdir, wd, symlinks=True)  # copy2: the mtimes stay, so nothing is out of date
    outputs = {p: p.stat().st_mtime_ns for p in (wd / "results").rglob("*") if p.is_file()}
    draw = wd / "resources/draws/eth_ucy/zara1/tiny/seed0.npz"
    good = draw.read_bytes()
    _flip_inside(draw, "train__obs.npy")  # the zip directory is sound: only reading the array tells
    done = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", env=study_env, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert "resources/draws/eth_ucy/zara1/tiny/seed0.npz: its array train__obs.npy is damaged (Bad CRC-32" in out
    assert {p: p.stat().st_mtime_ns for p in outputs if p.is_file()} == outputs  # no result deleted or rewritten
    assert _follow_rebuild_advice(wd, out, study_env) == ["resources/draws/eth_ucy/zara1/tiny/seed0.npz"]
    assert draw.read_bytes() == good and _nothing_to_do(wd, study_env)  # the cell's jobs stay done

    # Another split's windows copied over zara1's (a valid file of this code): refused, not read as zara1.
    windows = wd / "resources/windows/eth_ucy/zara1.npz"
    split_files = {p: p.read_bytes() for p in [windows, *sorted((wd / "resources/draws/eth_ucy/zara1").rglob("*.npz"))]}
    shutil.copy(wd / "resources/windows/thor_magni/scenario5.npz", windows)
    done = snakemake(wd, "-n", "--configfile", "config/quick.yaml", env=study_env, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert ("resources/windows/eth_ucy/zara1.npz: holds the windows of split thor_magni/scenario5, format 1, "
            "not the windows of split eth_ucy/zara1, format 1") in out
    rebuilt = _follow_rebuild_advice(wd, out, study_env)  # the windows and the draws cut from them
    assert sorted(wd / f for f in rebuilt) == sorted(split_files)
    assert {p: p.read_bytes() for p in split_files} == split_files and _nothing_to_do(wd, study_env)
    assert {p: p.stat().st_mtime_ns for p in outputs if p.is_file()} == outputs


@pytest.mark.e2e
def test_a_wrong_dataset_entry_stops_the_run_before_any_job_and_reverting_it_leaves_the_study_done(
        quick_study, tmp_path, study_env):
    wd = tmp_path / "copy"
    shutil.copytree(quick_study.workdir, wd, symlinks=True)
    outputs = {p: p.stat().st_mtime_ns for p in (wd / "results").rglob("*") if p.is_file()}
    outputs |= {p: p.stat().st_mtime_ns for p in (wd / "resources").rglob("*") if p.is_file()}
    wrong = wd / "wrong.yaml"
    wrong.write_text("datasets:\n  eth_ucy:\n    format:\n      columns: {frame: 0, id: 1, x: 7, y: 3}\n")
    done = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", str(wrong), env=study_env, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert "datasets.eth_ucy.format: data/eth_ucy_sgan_split/all_data/crowds_zara01.txt: format.columns.x = 7 but " \
           "lines have 4 fields" in out, out[-3000:]
    files = copy.deepcopy(load_config()["datasets"]["eth_ucy"]["files"])
    entry = next(f for f in files if f["path"] == "all_data/crowds_zara01.txt")
    entry["sha256"] = "0" * 64
    wrong.write_text(yaml.safe_dump({"datasets": {"eth_ucy": {"files": files}}}))
    done = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", str(wrong), env=study_env, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert (f"datasets.eth_ucy: the sha256 of eth_ucy_sgan_split/all_data/crowds_zara01.txt is {'0' * 64}, but the "
            "file under data and the mirror's copy") in out, out[-3000:]
    assert {p: p.stat().st_mtime_ns for p in outputs if p.is_file()} == outputs  # nothing ran, nothing deleted
    assert _nothing_to_do(wd, study_env)  # the entry reverted: the study is as it was


@pytest.mark.e2e
def test_a_failed_aggregate_or_report_keeps_the_last_tables_and_page(quick_study, tmp_path, study_env):
    wd = tmp_path / "copy"
    shutil.copytree(quick_study.workdir, wd, symlinks=True)
    tables = {p: p.read_bytes() for p in sorted((wd / "results/tables").glob("*.csv"))}
    assert len(tables) == 3
    errors = wd / "results/eval/eth_ucy/zara1/tiny/cv/seed0.csv"
    shutil.copy2(errors, tmp_path / "errors.csv")
    text = errors.read_text()
    errors.write_text(text[: len(text) // 2])  # cut in the middle of a line
    failed = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", env=study_env, timeout=300)
    assert failed.returncode != 0 and "results/eval/eth_ucy/zara1/tiny/cv/seed0.csv" in failed.stdout + failed.stderr
    assert {p: p.read_bytes() for p in tables} == tables  # Snakemake restored the tables
    shutil.copy2(tmp_path / "errors.csv", errors)  # repaired, with its old mtime: the study is as it was
    assert _nothing_to_do(wd, study_env)

    # A report job that fails (here: an emptied summary.csv) restores the previous page.
    page = (wd / "results/report.html").read_bytes()
    summary = wd / "results/tables/summary.csv"
    summary.write_text(summary.read_text().splitlines()[0] + "\n")
    failed = snakemake(wd, "--cores", "1", "--configfile", "config/quick.yaml", "--allowed-rules", "report",
                       env=study_env, timeout=300)
    assert failed.returncode != 0 and "summary.csv: empty" in failed.stdout + failed.stderr
    assert (wd / "results/report.html").read_bytes() == page


@pytest.mark.e2e
def test_an_edited_model_record_is_refused_and_its_rebuild_command_reruns_its_job(quick_study, tmp_path, study_env):
    wd = tmp_path / "copy"
    shutil.copytree(quick_study.workdir, wd, symlinks=True)
    run = Study.from_config(load_config("config/quick.yaml")).kept_runs()[0]
    record = wd / run.model_json()
    edited = json.loads(record.read_text())
    edited["variant"]["train"]["gamma"] = 0.5  # the same weights, another policy
    record.write_text(json.dumps(edited))
    command = [sys.executable, "-m", "medirl", "forecast", "--model", run.model_pt(), "--windows",
               run.cell().draw_npz()]
    done = subprocess.run(command, cwd=wd, capture_output=True, text=True, timeout=300, env=study_env)
    assert done.returncode == 2 and "training_sha256 differs" in done.stderr, done.stderr[-3000:]
    errors = (wd / run.eval_csv()).read_bytes()
    job = run.job()
    assert _follow_rebuild_advice(wd, done.stderr, study_env) == [job.train_dir(), job.eval_dir()]
    assert (wd / run.eval_csv()).read_bytes() == errors  # the same run again
    done = subprocess.run(command, cwd=wd, capture_output=True, text=True, timeout=300, env=study_env)
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.mark.e2e
def test_snakemake_report_bundles_the_registered_outputs(quick_study):
    wd = quick_study.workdir
    zpath = wd / "results/snakemake_report.zip"
    done = snakemake(wd, "--configfile", "config/quick.yaml", "--report", str(zpath), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    names = {Path(n).name for n in zipfile.ZipFile(zpath).namelist()}
    assert {"metrics.csv", "summary.csv", "report.html", "loss_all.png", "diff_vs_cv.png", "scene_forecasts.png",
            "scene_reward.png"} <= names


@pytest.mark.e2e
def test_only_kept_and_shared_runs_have_a_checkpoint_and_it_re_forecasts_the_same_errors(quick_study):
    wd = quick_study.workdir
    study = Study.from_config(load_config("config/quick.yaml"))
    kept = study.kept_runs()
    sources = {source.run(seed) for job in study.model_jobs()
               for source in [study.trained_by(job), *study.deterministic_sources(job)] if source
               for seed in study.seeds_of(job.subset)}
    assert kept and sources and set(study.checkpoint_runs()) == set(kept) | sources
    assert set(study.checkpoint_runs()) < set(study.model_runs())
    assert sorted(wd.glob("results/train/**/model.pt")) == sorted(wd / r.model_pt() for r in study.checkpoint_runs())
    for run in study.model_runs():  # every run keeps what the tables read, and its timings
        record = read_record(wd / run.model_json())
        source = study.trained_by(run.job())
        assert record.run == run and record.forecast_seconds > 0
        assert record.n_test == len(SplitData.load(wd / run.cell().draw_npz()).test)
        if source is None:
            assert record.trained_by is None and len(record.epoch_seconds) == record.epochs_run
            continue
        # A forecast-only entry: its parent's network and losses, no epoch of its own.
        assert record.trained_by == source.run(run.seed) and record.epoch_seconds == ()
        assert (wd / run.losses_csv()).read_bytes() == (wd / source.run(run.seed).losses_csv()).read_bytes()
        assert record.state_dict_sha256 == read_record(wd / source.run(run.seed).model_json()).state_dict_sha256
    # A kept model re-forecasts its run's errors; the network extended_no_blend forecasts with gives
    # its errors when forecast with cv_blend 0.
    no_blend = next(r for r in study.model_runs() if r.method == "extended_no_blend" and study.trained_by(r.job()))
    for run, model, assignments in ((kept[0], kept[0], []),
                                    (no_blend, study.trained_by(no_blend.job()).run(no_blend.seed), ["cv_blend=0.0"])):
        out = wd / "reforecast.csv"
        done = subprocess.run([sys.executable, "-m", "medirl", "forecast", "--model", model.model_pt(),
                               "--windows", run.cell().draw_npz(), "--out", str(out),
                               *[arg for a in assignments for arg in ("--set", a)]],
                              cwd=wd, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        assert out.read_bytes() == (wd / run.eval_csv()).read_bytes(), run


@pytest.mark.e2e
def test_bench_overhead_reads_the_finished_study(quick_study):
    done = subprocess.run([sys.executable, "-m", "medirl.bench", "overhead", "--study-dir", str(quick_study.workdir),
                           "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    config = load_config("config/quick.yaml")
    study = Study.from_config(config)
    tiny = [job for job in study.model_jobs() if job.subset == "tiny"]
    assert result["subset"] == "tiny" and result["jobs"] == len(tiny)  # the subset with fewest training windows
    assert result["runs"] == len(study.seeds_of("tiny"))
    assert result["overhead_s"] == pytest.approx(result["wall_s"] - result["epoch_s"] - result["forecast_s"])
    assert result["overhead_per_run_s"] == pytest.approx(result["overhead_s"] / result["runs"])
    assert 0 < result["overhead_s"] < result["wall_s"]
    assert "per-job overhead" in done.stdout and "per-run overhead" in done.stdout
