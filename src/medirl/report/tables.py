"""The derived tables of the report, each computed from ``summary.csv``/``metrics.csv`` only.

Ranking, hypotheses, the extension's parts, ETH/UCY benchmark, reproduction, run times and
the fitted blend weights; each is written as a CSV next to the report and printed on the page. Paired differences are the
``vs_{reference}_*`` columns of :func:`medirl.aggregate.summary_table`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import pandas as pd
from scipy.stats import norm

from medirl import study
from medirl.report.config import ReportConfig
from medirl.report.scope import ReportScope, panels
from medirl.report.published import ETH_UCY_SPLITS, HYPOTHESES, KDE_NLL, RAW, clustered, is_extension, label

#: Columns of the benchmark table after method, forecast and n_seeds: per split and for the mean over the
#: splits, ADE and FDE (or, on a KDE-NLL row, kde_nll), each with its standard deviation over seeds (NaN: one seed).
BENCHMARK_CELLS = tuple(f"{s}_{m}{sd}" for s in ETH_UCY_SPLITS + ("mean",) for m in ("ade", "fde", "kde_nll")
                        for sd in ("", "_sd"))


def _ade(summary: pd.DataFrame, subset: str) -> pd.DataFrame:
    """The ADE rows of one subset of summary.csv."""
    return summary[(summary["subset"] == subset) & (summary["metric"] == "ade")]


def ranking_table(summary: pd.DataFrame, subset: str, variants: Sequence[str], baselines: Sequence[str]) -> pd.DataFrame:
    """Variants ranked by mean ADE, lowest first, per (dataset, split) and per dataset.

    A dataset-level row ("mean" split) averages the split means and ranks only variants
    run on every split of that dataset. Baselines and this project's extensions
    (:func:`~medirl.report.published.is_extension`) are listed alongside (``kind``
    ``baseline`` / ``extension``) so the sentence can place them, but only the paper's
    variants are counted in ``rank``.
    """
    ade = _ade(summary, subset)
    rows = []
    for dataset, block in ade.groupby("dataset", sort=True):
        splits = sorted(block["split"].unique())
        groups = [(s, block[block["split"] == s]) for s in splits]
        if len(splits) > 1:
            wide = block.pivot(index="method", columns="split", values="mean").dropna()
            groups.append(("mean", wide.mean(axis=1).rename("mean").reset_index()))
        for split, g in groups:
            g = g[g["method"].isin(list(variants) + list(baselines))].sort_values(["mean", "method"])
            rank = 0
            for method, value in zip(g["method"], g["mean"]):
                kind = _kind(method, baselines)
                rank += kind == "variant"
                rows.append({"dataset": dataset, "split": split, "subset": subset, "kind": kind,
                             "rank": rank if kind == "variant" else pd.NA, "method": method, "ade": value})
    return pd.DataFrame(rows, columns=["dataset", "split", "subset", "kind", "rank", "method", "ade"])


def _kind(method: str, baselines: Sequence[str]) -> str:
    """``baseline`` (one of ``baselines``), ``extension`` (this project's, not the paper's) or ``variant``
    (the paper's ablations)."""
    return "baseline" if method in baselines else "extension" if is_extension(method) else "variant"


def ranking_sentence(ranking: pd.DataFrame, dataset: str, split: str) -> str:
    """The paper's ranking sentence for one (dataset, split-or-'mean') from :func:`ranking_table`.

    It ranks the paper's variants only; an extension is named after it, marked as one.
    """
    g = ranking[(ranking["dataset"] == dataset) & (ranking["split"] == split)]
    variants = g[g["kind"] == "variant"]
    text = "The ranking from lowest displacement to highest displacement is as follows: " + ", ".join(
        f"{label(m)} ({v:.3f} m)" for m, v in zip(variants["method"], variants["ade"])) + "."
    anchor = g[g["method"] == study.ANCHOR]
    value = float(anchor["ade"].iloc[0]) if not anchor.empty else math.nan
    if not anchor.empty:
        beaten = int((variants["ade"] < value).sum())
        text += (f" {label(study.ANCHOR)} scores {value:.3f} m; "
                 f"{beaten} of {len(variants)} variant(s) have a lower mean ADE.")
    extensions = g[g["kind"] == "extension"]
    for m, v in zip(extensions["method"], extensions["ade"]):
        versus = "" if anchor.empty else f", {'below' if v < value else 'not below'} {label(study.ANCHOR).lower()}"
        text += f" Not ranked with the paper's variants: {label(m)} scores {v:.3f} m{versus}."
    return text


#: Two-sided level and power of the minimal detectable effect (:func:`detectable_effect`).
MDE_ALPHA, MDE_POWER = 0.05, 0.80


def detectable_effect(diff_lo: float, diff_hi: float, ci_level: float = 0.95) -> tuple[float, float]:
    """(CI half-width, minimal detectable effect at 80 % power) of a difference with CI [lo, hi].

    The standard error is read off the CI as ``(hi - lo) / (2 z)`` with ``z`` the normal
    quantile of ``ci_level``; the minimal detectable effect of a two-sided 5 % test with
    80 % power is ``(z_0.975 + z_0.8) * SE`` (about 2.8 SE). A true difference smaller than
    it would usually come out inconclusive: the study is too small to tell, not evidence
    that the effect is absent.
    """
    half = (diff_hi - diff_lo) / 2
    se = half / norm.ppf(0.5 + ci_level / 2)
    return half, (norm.ppf(1 - MDE_ALPHA / 2) + norm.ppf(MDE_POWER)) * se


def hypotheses_table(summary: pd.DataFrame, subset: str, variants: Sequence[str],
                     not_applicable: Mapping[tuple[str, str], str], reference: str,
                     ci_level: float) -> pd.DataFrame:
    """Verdict per (hypothesis, dataset, split) from the CI of ADE(variant) - ADE(``reference``).

    held: the CI lies wholly on the predicted side of 0; did not hold: wholly on the
    other side; inconclusive: it includes 0. Also listed: not applicable, not run, and
    no reference (the variant ran but the reference did not, so there is nothing to pair with).
    Each judged row states the study's power (:func:`detectable_effect` of the CI, whose
    coverage is ``ci_level``): ``ci_half_width`` and ``mde80``, the smallest difference it
    would detect with 80 % power.
    """
    ade = _ade(summary, subset)
    rows = []
    for h in HYPOTHESES:
        for dataset, split in panels(summary):
            base = {"variant": h.variant, "hypothesis": h.statement, "expected": h.expected,
                    "dataset": dataset, "split": split, "subset": subset}
            hit = ade[(ade["dataset"] == dataset) & (ade["split"] == split) & (ade["method"] == h.variant)]
            if (dataset, h.variant) in not_applicable:
                rows.append({**base, "verdict": "not applicable"})
            elif h.variant not in variants or hit.empty:
                rows.append({**base, "verdict": "not run"})
            else:
                paired = paired_comparison(hit.iloc[0], reference, ci_level)
                found = paired.pop("direction")
                verdict = ("inconclusive" if found == "inconclusive" else "held" if found == h.expected
                           else "did not hold" if found in ("lower", "higher") else "no reference")
                rows.append({**base, **paired, "verdict": verdict})
    return pd.DataFrame(rows, columns=["variant", "hypothesis", "expected", "dataset", "split", "subset",
                                       *PAIRED_COLUMNS, "verdict"])


#: What :func:`paired_comparison` gives of a comparison, in the order of the tables' columns.
PAIRED_COLUMNS = ("diff", "diff_lo", "diff_hi", "p_holm", "ci_half_width", "mde80")


def paired_comparison(row: pd.Series, reference: str, ci_level: float) -> dict:
    """One ``summary.csv`` row's paired comparison with ``reference`` (its ``vs_{reference}_*`` columns,
    :func:`medirl.aggregate.summary_table`): the difference ``method - reference`` with its CI, Holm's p,
    the CI's half-width and the effect it would detect with 80 % power (:func:`detectable_effect`), and
    ``direction``, the CI's reading (``lower``, ``higher``, ``inconclusive``; NaN where not compared).
    The paper's hypotheses (:func:`hypotheses_table`) and the extension's parts (:func:`parts_table`) both read it."""
    ref = f"vs_{reference}_"
    if ref + "diff" not in row.index:  # a table whose statistics did not pair with this reference
        return {**dict.fromkeys(PAIRED_COLUMNS, math.nan), "direction": math.nan}
    half, mde = detectable_effect(row[ref + "diff_lo"], row[ref + "diff_hi"], ci_level)
    return {"diff": row[ref + "diff"], "diff_lo": row[ref + "diff_lo"], "diff_hi": row[ref + "diff_hi"],
            "p_holm": row[ref + "p_holm"], "ci_half_width": half, "mde80": mde, "direction": row[ref + "direction"]}


#: The metrics the extension's ablation compares (:func:`parts_table`), in the order shown: the deterministic
#: forecast's ADE and FDE, the clustered best-of-K ADE and the KDE-NLL.
PART_METRICS = ("ade", "fde", "ade_best20", "kde_nll")
#: Columns of :func:`parts_table`.
PART_COLUMNS = ("variant", "parent", "changes", "metric", "dataset", "split", "subset", *PAIRED_COLUMNS, "reading")


def parts_table(summary: pd.DataFrame, subset: str, parents: Mapping[str, str], changes: Mapping[str, str],
                variants: Sequence[str], not_applicable: Mapping[tuple[str, str], str],
                ci_level: float) -> pd.DataFrame:
    """What each part of an entry does: per variant that ``extends`` another (``parents``: variant -> that
    entry, :attr:`medirl.study.Study.parents`), metric of :data:`PART_METRICS` and (dataset, split) of
    ``subset``, the paired difference variant - parent (same windows, same seeds) as :func:`paired_comparison`
    reads it, with ``changes`` (variant -> the settings it changes, in words) beside it.

    ``reading`` is the CI's: ``lower`` (the variant without the part has the lower error: the part costs
    accuracy there), ``higher`` (the part helps), ``inconclusive``, ``identical`` (every paired difference 0:
    the part does not act on this metric, as K-means does not on the deterministic forecast); or
    ``not applicable``, ``not run``, and
    ``no reference`` (the parent did not run there, or the statistics did not pair with it).
    """
    sel = summary[summary["subset"] == subset]
    rows = []
    for variant, parent in parents.items():
        if variant not in variants:
            continue
        for metric in PART_METRICS:
            by_metric = sel[sel["metric"] == metric]
            for dataset, split in panels(summary):
                base = {"variant": variant, "parent": parent, "changes": changes.get(variant, ""), "metric": metric,
                        "dataset": dataset, "split": split, "subset": subset}
                hit = by_metric[(by_metric["dataset"] == dataset) & (by_metric["split"] == split)
                                & (by_metric["method"] == variant)]
                if (dataset, variant) in not_applicable:
                    rows.append({**base, "reading": "not applicable"})
                elif hit.empty:
                    rows.append({**base, "reading": "not run"})
                else:
                    paired = paired_comparison(hit.iloc[0], parent, ci_level)
                    found = paired.pop("direction")
                    reading = found if found in ("lower", "higher", "inconclusive") else "no reference"
                    if reading == "inconclusive" and paired["diff_lo"] == paired["diff_hi"] == 0.0:
                        reading = "identical"  # every window's error the same: the part does not act on this metric
                    rows.append({**base, **paired, "reading": reading})
    return pd.DataFrame(rows, columns=list(PART_COLUMNS))


#: Columns of :func:`fitted_blend_table`: a run's key, then :data:`medirl.report.inputs.FIT_COLUMNS` and
#: :data:`medirl.report.inputs.CHOICE_COLUMN`.
FITTED_COLUMNS = ("dataset", "split", "subset", "method", "seed", "cv_blend", "cv_blend_val_ade",
                  "cv_blend_val_ade_policy", "cv_blend_n_val", "deterministic_network")


def fitted_blend_table(runs: pd.DataFrame) -> pd.DataFrame:
    """The blend weight each run fitted on its validation windows (``cv_blend: fit``, :mod:`medirl.blend`), with
    the validation ADE at that weight and at 0 (the policy alone), the windows it was fitted on and the entry whose
    network gave its deterministic forecast (``deterministic_from``, :mod:`medirl.choice`; empty where it chose
    among none); one row per run that fitted one (``runs``: :func:`medirl.report.inputs.load_histories`'s), sorted by run."""
    if runs.empty or "cv_blend" not in runs:
        return pd.DataFrame(columns=list(FITTED_COLUMNS))
    fitted = runs[runs["cv_blend"].notna()][list(FITTED_COLUMNS)]
    return fitted.sort_values(list(FITTED_COLUMNS[:5])).reset_index(drop=True)


def benchmark_rows(scope: ReportScope, draws: int) -> list[tuple[str, tuple[str, ...], list[str]]]:
    """The benchmark table's row groups: (forecast label, its metrics.csv columns, the methods with such rows).

    The deterministic forecasts (baselines, then variants); best-of-20 over the first K raw draws
    (the sampled baselines, then the variants); best-of-20 over ``draws`` draws clustered to K (only
    where the forecaster uses the shared reduction: a baseline that keeps raw draws, as CVM-S, has
    none); the KDE-NLL of the draws. Each best-of-20 row sits beside the stochastic baselines it must beat.
    """
    variants = list(scope.variants)
    return [("deterministic", ("ade", "fde"), list(scope.baselines) + variants),
            (RAW, ("ade_best20_raw", "fde_best20_raw"), list(scope.sampled_baselines) + variants),
            (clustered(draws), ("ade_best20", "fde_best20"), list(scope.clustered_baselines) + variants),
            (KDE_NLL, ("kde_nll",), list(scope.sampled_baselines) + variants)]


def benchmark_table(metrics: pd.DataFrame, cfg: ReportConfig, scope: ReportScope, draws: int) -> pd.DataFrame:
    """ETH/UCY numbers of this run per split and their mean over the five splits (:func:`benchmark_rows`).

    Each cell is the mean over seeds of a seed's mean over the split's test windows (``metrics.csv``)
    and its standard deviation over seeds (sample SD; NaN with one seed); the "mean" cells are the
    mean and SD over seeds of each seed's mean over the five splits (shown only when all five ran).
    """
    sel = metrics[(metrics["dataset"] == cfg.benchmark_dataset) & (metrics["subset"] == cfg.benchmark_subset)]
    rows = []
    for kind, columns, methods in benchmark_rows(scope, draws):
        names = ("kde_nll",) if len(columns) == 1 else ("ade", "fde")
        for method in methods:
            per_seed = sel[sel["method"] == method].pivot_table(index="seed", columns="split", values=list(columns))
            if per_seed.empty or per_seed.isna().all().all():
                continue
            row = {"method": method, "forecast": kind, "n_seeds": len(per_seed)}
            for col, name in zip(columns, names):
                table = per_seed[col] if col in per_seed else pd.DataFrame(index=per_seed.index)
                table = table.reindex(columns=list(ETH_UCY_SPLITS))
                # The benchmark mean is defined over all five splits; partial means are not shown.
                table["mean"] = table.mean(axis=1, skipna=False)
                for split in ETH_UCY_SPLITS + ("mean",):
                    values = table[split].dropna()
                    row[f"{split}_{name}"] = float(values.mean()) if len(values) else math.nan
                    row[f"{split}_{name}_sd"] = float(values.std(ddof=1)) if len(values) > 1 else math.nan
            rows.append(row)
    return pd.DataFrame(rows, columns=["method", "forecast", "n_seeds", *BENCHMARK_CELLS])


def reproduction_table(summary: pd.DataFrame, metrics: pd.DataFrame, subset: str,
                       variants: Sequence[str], baselines: Sequence[str]) -> pd.DataFrame:
    """This run's ADE, FDE, NL-ADE (+flagged fraction) and accuracy per dataset, per variant.

    ADE/FDE are the summary means; NL-ADE, flagged fraction and accuracy are the seed
    means of metrics.csv. A dataset with several splits is averaged over its splits.
    """
    m = metrics[metrics["subset"] == subset].groupby(["dataset", "split", "method"])[
        ["nl_ade", "nl_fraction", "accuracy"]].mean().reset_index()
    s = summary[(summary["subset"] == subset) & summary["metric"].isin(["ade", "fde"])].pivot_table(
        index=["dataset", "split", "method"], columns="metric", values="mean").reset_index()
    both = s.merge(m, on=["dataset", "split", "method"], how="left")
    out = both.groupby(["dataset", "method"])[["ade", "fde", "nl_ade", "nl_fraction", "accuracy"]].mean()
    out["n_splits"] = both.groupby(["dataset", "method"])["split"].nunique()
    out = out.reset_index()
    out = out[out["method"].isin(list(variants) + list(baselines))]
    out["subset"] = subset
    return out[["dataset", "subset", "method", "n_splits", "ade", "fde", "nl_ade", "nl_fraction", "accuracy"]]


def run_time_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean epochs and training seconds over seeds per (dataset, split, subset, variant)."""
    if runs.empty:
        return pd.DataFrame(columns=["dataset", "split", "subset", "method", "n_seeds", "epochs", "train_seconds"])
    g = runs.groupby(["dataset", "split", "subset", "method"])
    return g.agg(n_seeds=("seed", "nunique"), epochs=("epochs", "mean"),
                 train_seconds=("train_seconds", "mean")).reset_index()


def derived_tables(summary: pd.DataFrame, metrics: pd.DataFrame, runs: pd.DataFrame, scope: ReportScope,
                   cfg: ReportConfig, draws: int, ci_level: float) -> dict[str, pd.DataFrame]:
    """Every derived table by name (each written as ``{name}.csv``), for the headline subset; ``draws``:
    the trajectories per window the shared sampler reduces to K (``base: oversample``), ``ci_level``:
    the coverage of summary.csv's CIs (:attr:`medirl.study.StatsConfig.ci_level`)."""
    return {
        "ranking": ranking_table(summary, scope.headline, scope.variants, scope.baselines),
        "hypotheses": hypotheses_table(summary, scope.headline, scope.variants, scope.not_applicable,
                                       scope.reference, ci_level),
        "parts": parts_table(summary, scope.headline, scope.parents, scope.changes, scope.variants,
                             scope.not_applicable, ci_level),
        "fitted_blend": fitted_blend_table(runs),
        "benchmark": benchmark_table(metrics, cfg, scope, draws),
        "reproduction": reproduction_table(summary, metrics, scope.headline, scope.variants, scope.baselines),
        "run_times": run_time_table(runs),
    }
