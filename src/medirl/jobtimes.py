"""Job times of a finished study: the per-job overhead of the model jobs, and seconds per job type.

Read from what a run leaves behind (no config needed): Snakemake's
``benchmarks/{rule}/<path>.tsv`` (column ``s``: the job's wall seconds, from the
start of its process to its end; ``cpu_time``: CPU seconds Snakemake sampled) and
each model run's record (:class:`medirl.record.RunRecord`, :meth:`RunKey.model_json`:
``epoch_seconds``, the wall seconds of each training epoch, and ``forecast_seconds``,
forecasting and scoring the test windows, plus a fitted blend's ``cv_blend_fit.seconds``,
forecasting the validation windows (:mod:`medirl.blend`); ``n_train``).

Overhead of a model job (rule ``model``: one variant, every seed of its subset, in
one process; :class:`medirl.study.ModelJob`)::

    overhead = s - sum over its runs (sum(epoch_seconds) + forecast_seconds [+ cv_blend_fit.seconds])
    overhead per run = overhead / runs

i.e. everything the job spends on neither learning nor forecasting: the interpreter
and Snakemake's script preamble, imports (torch is about 1.5 s of it, once per job),
reading the cells' windows, building the lattice, the features and the networks,
writing the outputs. The report is the mean over the model jobs of the smallest
subset (the subset whose runs have the fewest training windows), where that
start-up dominates. On a machine shared with other work the wall seconds, and so
the overhead, grow with the load; ``cpu_time`` is shown beside it.

``python -m medirl.bench overhead [--study-dir DIR] [--subset NAME] [--json]``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import pandas as pd

from medirl.record import read_record
from medirl.study import Cell, ModelJob, RunKey

__all__ = ["MODEL_RULES", "OverheadSummary", "job_times", "model_overhead", "job_type_table", "report_lines"]

MODEL_RULES = ("model",)
"""Rules whose jobs are model jobs (:class:`medirl.study.ModelJob`, benchmarks in ``benchmarks/model/``)."""


def _key(rule: str, rel: Path) -> dict:
    """Model-job, run or cell fields of a benchmark path below ``benchmarks/{rule}/`` (empty for whole-study jobs)."""
    if rule in MODEL_RULES:
        job = ModelJob.from_benchmark(rel)
        return {"dataset": job.dataset, "split": job.split, "subset": job.subset, "method": job.variant}
    if len(rel.parts) == 5:  # a job of one run (rule baseline: one per cell and baseline)
        return RunKey.from_run_file(rel, ".tsv", f"a benchmarks/{rule}/ run").as_dict()
    if len(rel.parts) == 4:
        seed = rel.stem.removeprefix("seed")
        if not seed.isdigit():
            raise ValueError(f"benchmarks/{rule}/{rel}: not a '.../seed{{N}}.tsv' cell benchmark")
        return asdict(Cell(*rel.parts[:3], seed=int(seed)))
    return {}


def job_times(study_dir: str | Path) -> pd.DataFrame:
    """One row per benchmark file: ``rule``, the run/cell fields it has, ``s``, ``cpu_time``."""
    bench = Path(study_dir) / "benchmarks"
    if not bench.is_dir():
        raise ValueError(f"{bench}: no benchmarks folder (run the study first)")
    rows = []
    for path in sorted(bench.rglob("*.tsv")):
        rel = path.relative_to(bench)
        rule = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        table = pd.read_csv(path, sep="\t")
        if "s" not in table.columns or table.empty:
            raise ValueError(f"{path}: not a Snakemake benchmark file (no 's' row)")
        key = _key(rule, Path(*rel.parts[1:])) if len(rel.parts) > 1 else {}
        rows.append({"rule": rule, **key, "s": float(table["s"].iloc[-1]),
                     "cpu_time": float(table["cpu_time"].iloc[-1]) if "cpu_time" in table else float("nan")})
    if not rows:
        raise ValueError(f"{bench}: no benchmark files")
    return pd.DataFrame(rows)


def _model_rows(study_dir: Path, times: pd.DataFrame) -> pd.DataFrame:
    """The model jobs' benchmark rows with their run records' timings and the overhead."""
    models = times[times["rule"].isin(MODEL_RULES)].copy()
    if models.empty:
        raise ValueError(f"{study_dir / 'benchmarks'}: no model job benchmarks (rules {MODEL_RULES})")
    extra = []
    for row in models.itertuples(index=False):
        # Seed "*": the glob of the records of every run the job wrote (no config says which seeds).
        pattern = ModelJob(row.dataset, row.split, row.subset, row.method).run("*").model_json()
        paths = sorted(study_dir.glob(pattern))
        if not paths:
            raise ValueError(f"{study_dir / pattern}: no such file (the model job's run records)")
        records = [read_record(path) for path in paths]
        unscored = [str(path) for path, r in zip(paths, records) if r.forecast_seconds is None]
        if unscored:
            raise ValueError(f"{unscored[0]}: the run was not scored in its job (no forecast_seconds)")
        extra.append({"runs": len(records), "n_train": sum(r.n_train for r in records) / len(records),
                      "epoch_s": sum(sum(r.epoch_seconds) for r in records),
                      "forecast_s": sum(r.forecast_seconds + (r.cv_blend_fit.seconds if r.cv_blend_fit else 0.0)
                                        for r in records)})
    models = pd.concat([models.reset_index(drop=True), pd.DataFrame(extra)], axis=1)
    overhead = models["s"] - models["epoch_s"] - models["forecast_s"]
    return models.assign(overhead_s=overhead, overhead_per_run_s=overhead / models["runs"])


@dataclass(frozen=True)
class OverheadSummary:
    """Mean per-job overhead of the model jobs on one subset (module docstring)."""

    subset: str
    """The subset measured (default: the one with the fewest training windows)."""
    jobs: int
    """Model jobs measured."""
    runs: float
    """Mean runs (seeds) per job."""
    n_train: float
    """Mean training windows of those runs."""
    wall_s: float
    """Mean job wall seconds (benchmark ``s``)."""
    epoch_s: float
    """Mean summed epoch seconds."""
    forecast_s: float
    """Mean forecast (and scoring) seconds."""
    overhead_s: float
    """Mean ``s -`` the job's epoch and forecast seconds: the per-job overhead."""
    overhead_per_run_s: float
    """Mean per-job overhead divided by the job's runs: the start-up each run costs."""
    cpu_s: float
    """Mean benchmark ``cpu_time`` (CPU seconds Snakemake sampled)."""


def model_overhead(study_dir: str | Path, subset: str | None = None,
                   times: pd.DataFrame | None = None) -> OverheadSummary:
    """Mean overhead of the model jobs of ``subset`` (None: the subset with the fewest training windows)."""
    study_dir = Path(study_dir)
    models = _model_rows(study_dir, job_times(study_dir) if times is None else times)
    if subset is None:
        subset = models.groupby("subset")["n_train"].mean().idxmin()
    chosen = models[models["subset"] == subset]
    if chosen.empty:
        raise ValueError(f"no model job of subset {subset!r} (subsets with model jobs: {sorted(set(models['subset']))})")
    mean = chosen[["runs", "n_train", "s", "epoch_s", "forecast_s", "overhead_s", "overhead_per_run_s",
                   "cpu_time"]].mean()
    return OverheadSummary(subset=str(subset), jobs=len(chosen), runs=float(mean["runs"]),
                           n_train=float(mean["n_train"]), wall_s=float(mean["s"]), epoch_s=float(mean["epoch_s"]),
                           forecast_s=float(mean["forecast_s"]), overhead_s=float(mean["overhead_s"]),
                           overhead_per_run_s=float(mean["overhead_per_run_s"]), cpu_s=float(mean["cpu_time"]))


def job_type_table(times: pd.DataFrame) -> pd.DataFrame:
    """Jobs, mean and total wall seconds and mean CPU seconds per (rule, subset)."""
    keyed = times.assign(subset=times["subset"].fillna("-") if "subset" in times else "-")
    out = keyed.groupby(["rule", "subset"], sort=False).agg(
        jobs=("s", "size"), mean_s=("s", "mean"), total_s=("s", "sum"), mean_cpu_s=("cpu_time", "mean"))
    return out.reset_index()


def report_lines(summary: OverheadSummary, table: pd.DataFrame) -> list[str]:
    """Human-readable report: the overhead, then the seconds per job type."""
    lines = [
        f"model jobs of subset {summary.subset!r}: {summary.jobs} jobs of {summary.runs:.1f} runs, "
        f"{summary.n_train:.0f} training windows per run on average",
        f"  wall {summary.wall_s:.2f} s = epochs {summary.epoch_s:.2f} s + forecast {summary.forecast_s:.2f} s "
        f"+ overhead {summary.overhead_s:.2f} s   (cpu_time {summary.cpu_s:.2f} s)",
        f"per-job overhead (mean wall - epochs - forecast): {summary.overhead_s:.2f} s",
        f"per-run overhead (the same over the job's {summary.runs:.1f} runs): {summary.overhead_per_run_s:.2f} s",
        "",
        "seconds per job type (benchmark s; total = job-seconds, divide by the cores for wall):",
        table.to_string(index=False, float_format=lambda v: f"{v:.2f}"),
        f"all jobs: {int(table['jobs'].sum())} jobs, {table['total_s'].sum():.0f} job-seconds",
    ]
    return lines
