"""Aggregation of the ablation study: per-window error files -> tables.

The unit of evidence is the per-window error (``results/eval/.../seed{seed}.csv``,
columns fixed in docs/DESIGN.md). Three tables are derived from them:

* :func:`aggregate_metrics` -> ``metrics.csv``: one row per
  (dataset, split, subset, method, seed), the window means of every metric, with the
  windows it was scored on (``scored_on``: ``test``, or ``val`` for a subset scored on
  validation windows, :class:`medirl.data.SubsetConfig`).
* :func:`split_table` -> ``splits.csv``: per (dataset, subset, method) and split, and over
  the dataset's splits (``mean``), the mean over seeds of each metric and its standard
  deviation over seeds (the seed spread).
* :func:`summary_table` -> ``summary.csv``: one row per
  (dataset, split, subset, method, metric) with the mean over seeds and windows, its
  95 % CI from a hierarchical bootstrap (seeds, then windows within a seed), and for
  every reference method (``original`` and the constant-velocity anchor ``cv`` by
  default) the paired difference ``method - reference`` with its bootstrap CI, the
  Wilcoxon signed-rank p, a sign-flip permutation p, the Holm-adjusted p across the
  methods compared with that reference, Cohen's d_z and the matched-pairs
  rank-biserial correlation (the statistics: :mod:`medirl.stats`).

The report derives its own tables (``hypotheses.csv`` among them) from these
(:mod:`medirl.report.tables`) and writes them with :func:`write_csv`.

The settings (replicates, CI level, references) are :class:`medirl.study.StatsConfig`, config
``stats``, which the :class:`~medirl.study.Study` holds parsed.

Sign convention everywhere: a difference is ``method - reference`` in metres (in nats for
``kde_nll``), so a negative difference means the method has the *lower* error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd

from medirl.fileio import atomic_write
from medirl.metrics import COLUMNS, SAMPLED_COLUMNS, summarise
from medirl.stats import (cohens_dz, direction, hierarchical_bootstrap, holm, percentile_ci, rank_biserial,
                          seed_mean, sign_flip_p, wilcoxon_p)
from medirl.study import RUN_FIELDS, RunKey, StatsConfig

#: Columns of a per-window error file, in order (docs/DESIGN.md).
EVAL_COLUMNS = tuple(COLUMNS)
#: Wildcards parsed from an eval path ``{dataset}/{split}/{subset}/{method}/seed{seed}.csv``.
KEYS = RUN_FIELDS
#: A block shares windows: every method of a block is scored on the same windows per seed.
BLOCK = ("dataset", "split", "subset")
#: Metrics that get bootstrap CIs and paired comparisons in ``summary.csv``.
SUMMARY_METRICS = ("ade", "fde", "ade_best20", "fde_best20", "kde_nll")
#: Columns of ``metrics.csv`` after the keys (the contract of ``medirl.metrics.summarise``).
METRIC_COLUMNS = ("n_windows", "ade", "fde", "nl_ade", "nl_fraction", *SAMPLED_COLUMNS, "accuracy")
#: Column naming the windows a row was scored on (``test`` or ``val``), after the keys.
SCORED_ON = "scored_on"
#: Metrics of ``splits.csv`` (seed mean and seed standard deviation each).
SPLIT_METRICS = ("ade", "fde", *SAMPLED_COLUMNS)


# --------------------------------------------------------------------------- loading


def parse_eval_path(path: str | os.PathLike) -> dict:
    """Wildcards of ``.../{dataset}/{split}/{subset}/{method}/seed{seed}.csv`` (root-agnostic;
    :meth:`medirl.study.RunKey.from_eval_csv`)."""
    return RunKey.from_eval_csv(path).as_dict()


def read_eval_file(path: str | os.PathLike) -> pd.DataFrame:
    """Read and validate one per-window error file; errors name the file and CSV line.

    Rules: exactly the DESIGN.md columns; unique ``window_id``; ``ade``/``fde`` finite and
    >= 0; ``nonlinear`` 0/1; the sampled columns (best-of-K, KDE-NLL) and ``accuracy`` either blank on
    every row (baselines) or finite on every row, so means never silently skip windows.
    """
    try:
        df = pd.read_csv(path, dtype={"window_id": str})
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ValueError(f"{path}: cannot read per-window errors ({exc})") from None
    if tuple(df.columns) != EVAL_COLUMNS:
        raise ValueError(f"{path}: columns {list(df.columns)} != expected {list(EVAL_COLUMNS)}")
    if df.empty:
        raise ValueError(f"{path}: no windows")

    def line(mask: np.ndarray) -> int:  # header is line 1
        return int(np.flatnonzero(mask)[0]) + 2

    dup = df["window_id"].duplicated().to_numpy()
    if dup.any():
        raise ValueError(f"{path}, line {line(dup)}: duplicate window_id {df['window_id'].iloc[line(dup) - 2]!r}")
    for col in ("ade", "fde"):
        v = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(v) | (v < 0)
        if bad.any():
            raise ValueError(f"{path}, line {line(bad)}: {col} must be a finite distance >= 0")
        df[col] = v
    nl = pd.to_numeric(df["nonlinear"].replace({"True": 1, "False": 0, True: 1, False: 0}), errors="coerce")
    bad = ~nl.isin([0, 1]).to_numpy()
    if bad.any():
        raise ValueError(f"{path}, line {line(bad)}: nonlinear must be 0/1")
    df["nonlinear"] = nl.astype(bool)
    for col in (*SAMPLED_COLUMNS, "accuracy"):
        v = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
        finite = np.isfinite(v)
        if finite.any() and not finite.all():
            raise ValueError(f"{path}, line {line(~finite)}: {col} is blank here but set on other rows")
        df[col] = v
    return df


def load_per_window(paths: Iterable[str | os.PathLike]) -> pd.DataFrame:
    """Concatenate per-window error files into one long frame: KEYS + EVAL_COLUMNS."""
    frames = []
    for path in paths:
        df = read_eval_file(path)
        for key, value in parse_eval_path(path).items():
            df[key] = value
        frames.append(df)
    if not frames:
        raise ValueError("no per-window error files given")
    out = pd.concat(frames, ignore_index=True)
    dup = out.duplicated(list(KEYS) + ["window_id"])
    if dup.any():
        row = out.loc[dup.idxmax(), list(KEYS)].to_dict()
        raise ValueError(f"the same (dataset, split, subset, method, seed) was given twice: {row}")
    return out[list(KEYS) + list(EVAL_COLUMNS)]


# ----------------------------------------------------------------------- aggregation


def _scored_on(subsets: Iterable[str], scored_on: Mapping[str, str] | None) -> list[str]:
    """The ``scored_on`` value of each subset (``test`` where ``scored_on`` does not name it)."""
    return [(scored_on or {}).get(subset, "test") for subset in subsets]


def aggregate_metrics(per_window: pd.DataFrame, out_csv: str | os.PathLike | None = None,
                      scored_on: Mapping[str, str] | None = None) -> pd.DataFrame:
    """``metrics.csv``: one row per (dataset, split, subset, method, seed), sorted by the keys.

    The per-seed numbers are :func:`medirl.metrics.summarise` (window means; ``nl_ade``
    over the windows flagged non-linear, reported with ``nl_fraction`` because most
    test futures are flagged; NaN where undefined, e.g. best-of-20 of baselines).
    ``scored_on`` maps a subset to the windows it was scored on (:attr:`medirl.study.Study.scored_on`;
    ``test`` where not given), the column :data:`SCORED_ON` after the keys.
    """
    rows = [
        {**dict(zip(KEYS, key)), **summarise(group)}
        for key, group in per_window.groupby(list(KEYS), sort=True)
    ]
    table = pd.DataFrame(rows, columns=list(KEYS) + list(METRIC_COLUMNS))
    table.insert(len(KEYS), SCORED_ON, _scored_on(table["subset"], scored_on))
    if out_csv is not None:
        write_csv(table, out_csv)
    return table


def split_table(metrics: pd.DataFrame, out_csv: str | os.PathLike | None = None) -> pd.DataFrame:
    """``splits.csv``: the seed mean and seed standard deviation of each :data:`SPLIT_METRICS` metric.

    One row per (dataset, subset, method, split) of ``metrics`` (:func:`aggregate_metrics`),
    and one per (dataset, subset, method) with split ``mean``: per seed, the mean over the
    dataset's splits (only for a method and seed scored on every split of the dataset in
    that subset), then the mean and standard deviation (``ddof = 1``; NaN with one seed)
    of those per-seed values. Columns: ``dataset, subset, scored_on, method, split,
    n_seeds``, then ``{metric}`` and ``{metric}_sd`` per metric.
    """
    group = ["dataset", "subset", SCORED_ON, "method"]
    value_cols = list(SPLIT_METRICS)
    parts = [metrics[group + ["split", "seed"] + value_cols]]
    n_splits = metrics.groupby(["dataset", "subset"])["split"].nunique()
    for key, g in metrics.groupby(group, sort=False):
        full = g.groupby("seed").filter(lambda s: s["split"].nunique() == n_splits[(key[0], key[1])])
        if n_splits[(key[0], key[1])] > 1 and not full.empty:
            per_seed = full.groupby("seed")[value_cols].mean().reset_index()
            parts.append(per_seed.assign(**dict(zip(group, key)), split="mean"))
    long = pd.concat(parts, ignore_index=True)
    agg = long.groupby(group + ["split"], sort=False)
    table = agg[value_cols].mean()
    for col in value_cols:
        table[f"{col}_sd"] = agg[col].std(ddof=1)
    table.insert(0, "n_seeds", agg["seed"].nunique())
    ordered = ["n_seeds"] + [c for m in value_cols for c in (m, f"{m}_sd")]
    table = table[ordered].reset_index()
    if out_csv is not None:
        write_csv(table, out_csv)
    return table


# ------------------------------------------------------------------- summary table


def _block_matrices(block: pd.DataFrame, where: str) -> tuple[list[int], list[str], dict[str, list[np.ndarray]]]:
    """Per seed, the (windows, methods) matrix of each metric, windows aligned by window_id.

    Pairing is by (seed, window_id): every method must have been scored on exactly the
    reference windows of that seed, otherwise a comparison would mix windows (the
    protocol pitfall that moves constant velocity on ETH by half a metre).
    """
    methods = sorted(block["method"].unique())
    seeds = sorted(int(s) for s in block["seed"].unique())
    per_metric: dict[str, list[np.ndarray]] = {m: [] for m in SUMMARY_METRICS}
    for seed in seeds:
        at_seed = block[block["seed"] == seed]
        windows = None
        for method in methods:
            ids = np.sort(at_seed.loc[at_seed["method"] == method, "window_id"].to_numpy(dtype=str))
            if ids.size == 0:
                raise ValueError(f"{where}: method {method!r} has no results for seed {seed}")
            if windows is None:
                windows, first = ids, method
            elif not np.array_equal(ids, windows):
                raise ValueError(
                    f"{where}, seed {seed}: methods {first!r} and {method!r} were scored on different "
                    "windows; paired comparisons need identical windows"
                )
        wide = at_seed.pivot(index="window_id", columns="method", values=list(SUMMARY_METRICS)).sort_index()
        for metric in SUMMARY_METRICS:
            per_metric[metric].append(wide[metric][methods].to_numpy(float))
    return seeds, methods, per_metric


def _block_rows(key: tuple, block: pd.DataFrame, block_idx: int, cfg: StatsConfig) -> list[dict]:
    """The ``summary.csv`` rows of one block (:func:`summary_table`); ``block_idx`` seeds its stream."""
    where = "/".join(str(k) for k in key)
    seeds, methods, per_metric = _block_matrices(block, where)
    # A stream per block (derived from the block's position) keeps results
    # independent of how many other blocks there are before it in the data.
    rng = np.random.default_rng([cfg.rng_seed, block_idx])
    # Bootstrap every (metric, method) column with the same draws, so paired
    # differences are column differences of the replicates.
    stacked = [np.concatenate([per_metric[m][i] for m in SUMMARY_METRICS], axis=1) for i in range(len(seeds))]
    present = np.all([np.isfinite(g).all(axis=0) for g in stacked], axis=0)
    safe = [np.where(present, g, 0.0) for g in stacked]
    reps = hierarchical_bootstrap(safe, cfg.n_boot, rng)
    point = seed_mean(safe)
    lo, hi = percentile_ci(reps, cfg.ci_level)
    pooled = np.concatenate(safe, axis=0)  # (total windows, columns), seeds stacked
    n_windows = pooled.shape[0]
    col = {(metric, meth): i * len(methods) + j for i, metric in enumerate(SUMMARY_METRICS) for j, meth in enumerate(methods)}

    block_rows = {}
    for (metric, meth), c in col.items():
        row = dict(zip(BLOCK, key), method=meth, metric=metric, n_seeds=len(seeds), n_windows=n_windows)
        ok = bool(present[c])
        row.update(mean=point[c] if ok else math.nan, ci_lo=lo[c] if ok else math.nan, ci_hi=hi[c] if ok else math.nan)
        block_rows[(metric, meth)] = row

    # Every (reference, metric, method) comparison of the block; one sign-flip matrix
    # serves all of them (the permutation draws dominate the cost on big splits).
    comparisons = [(ref, metric, meth) for ref in cfg.references if ref in methods
                   for metric in SUMMARY_METRICS for meth in methods
                   if meth != ref and present[col[(metric, meth)]] and present[col[(metric, ref)]]]
    diffs = np.stack([pooled[:, col[(metric, meth)]] - pooled[:, col[(metric, ref)]]
                      for ref, metric, meth in comparisons], axis=1) if comparisons else np.zeros((n_windows, 0))
    p_perm = sign_flip_p(diffs, cfg.n_perm, rng)
    for k, (ref, metric, meth) in enumerate(comparisons):
        c, r = col[(metric, meth)], col[(metric, ref)]
        d_lo, d_hi = percentile_ci(reps[:, c] - reps[:, r], cfg.ci_level)
        d = diffs[:, k]
        block_rows[(metric, meth)].update({
            f"vs_{ref}_diff": point[c] - point[r],
            f"vs_{ref}_diff_lo": float(d_lo),
            f"vs_{ref}_diff_hi": float(d_hi),
            f"vs_{ref}_p_wilcoxon": wilcoxon_p(d),
            f"vs_{ref}_p_perm": float(p_perm[k]),
            f"vs_{ref}_dz": cohens_dz(d),
            f"vs_{ref}_rank_biserial": rank_biserial(d),
            f"vs_{ref}_n_pairs": int(d.size),
            f"vs_{ref}_direction": direction(float(d_lo), float(d_hi)),
        })
    # Holm family: every method compared with the same reference, per metric.
    for ref in cfg.references:
        for metric in SUMMARY_METRICS:
            fam = [block_rows[(metric, meth)] for r, m_, meth in comparisons if r == ref and m_ == metric]
            for row, adj in zip(fam, holm([row[f"vs_{ref}_p_wilcoxon"] for row in fam])):
                row[f"vs_{ref}_p_holm"] = float(adj)
    return list(block_rows.values())


def summary_table(
    per_window: pd.DataFrame,
    cfg: StatsConfig | None = None,
    out_csv: str | os.PathLike | None = None,
    scored_on: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """``summary.csv``: mean, CI and paired comparisons per (dataset, split, subset, method, metric).

    Columns: the BLOCK keys, ``method, metric, n_seeds, n_windows`` (windows summed over
    seeds), ``mean, ci_lo, ci_hi`` (mean of seed means and its hierarchical-bootstrap
    percentile CI), then for every reference ``r`` in ``cfg.references`` that the block
    has: ``vs_r_diff, vs_r_diff_lo, vs_r_diff_hi`` (mean of ``method - r`` over seeds and
    windows with its paired hierarchical-bootstrap CI), ``vs_r_p_wilcoxon`` (signed-rank
    test on the pooled window differences), ``vs_r_p_perm`` (sign-flip permutation p of
    the mean difference), ``vs_r_p_holm`` (Holm over all methods compared with r within
    the block and metric), ``vs_r_dz``, ``vs_r_rank_biserial``, ``vs_r_n_pairs`` and
    ``vs_r_direction`` (lower/higher/inconclusive from the CI). Rows of r itself and
    metrics a method does not have (best-of-20 of baselines) hold NaN. After the BLOCK
    keys, :data:`SCORED_ON` names the windows scored (``scored_on`` as in :func:`aggregate_metrics`).
    """
    cfg = cfg or StatsConfig()
    rows = []
    for block_idx, (key, block) in enumerate(per_window.groupby(list(BLOCK), sort=True)):
        rows.extend(_block_rows(key, block, block_idx, cfg))

    columns = list(BLOCK) + ["method", "metric", "n_seeds", "n_windows", "mean", "ci_lo", "ci_hi"]
    for ref in cfg.references:
        columns += [f"vs_{ref}_{s}" for s in ("diff", "diff_lo", "diff_hi", "p_wilcoxon", "p_perm", "p_holm",
                                               "dz", "rank_biserial", "n_pairs", "direction")]
    table = pd.DataFrame(rows).reindex(columns=columns)
    for ref in cfg.references:  # counts stay integers although reference rows are blank
        table[f"vs_{ref}_n_pairs"] = table[f"vs_{ref}_n_pairs"].astype("Int64")
    order = {m: i for i, m in enumerate(SUMMARY_METRICS)}
    table = table.sort_values(list(BLOCK) + ["metric", "method"], key=lambda s: s.map(order) if s.name == "metric" else s)
    table = table.reset_index(drop=True)
    table.insert(len(BLOCK), SCORED_ON, _scored_on(table["subset"], scored_on))
    if out_csv is not None:
        write_csv(table, out_csv)
    return table


def write_csv(table: pd.DataFrame, path: str | os.PathLike) -> None:
    """Write ``table`` as the study's tables are written (6 significant digits), atomically so that an
    interrupted job never leaves a half table; the report writes its derived tables with it too."""
    atomic_write(path, lambda tmp: table.to_csv(tmp, index=False, float_format="%.6g"))
