"""The page: the template's context, formatted here, and the Jinja2 rendering.

Every value handed to the template is a string (or a list/dict of strings) formatted
here, so the template stays free of logic; the template ships with the package
(``medirl/report/templates/report.html.j2``).
"""

from __future__ import annotations

import base64
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import jinja2
import numpy as np
import pandas as pd
import yaml

from medirl import aggregate, stats
from medirl.blend import GRID
from medirl.conditions import condition_panels
from medirl.data.subsets import BUILTIN, SubsetConfig
from medirl.report.config import SCENE_FIGURES, ReportConfig
from medirl.report.scope import ReportScope
from medirl.report.published import (baseline_note, BEST_OF_20, BEST_OF_K, KDE_NLL, CV_PROTOCOL, CV_PROTOCOL_TOLERANCE, ETH_UCY_SPLITS,
                                     EXTENSION_NOTE, EXTENSIONS, FAHAD_2018, HYPOTHESES, PUBLISHED_ETH_UCY,
                                     REPLICATION_2024, REPLICATION_2024_RANKING, label)
from medirl.report.tables import PART_METRICS, ranking_sentence
from medirl.settings import PredictConfig
from medirl.study import ANCHOR, Study

#: The report template inside this package (``templates/``).
TEMPLATE = "report.html.j2"
#: Verdicts that judge a hypothesis (the others say why it was not judged).
JUDGED = ("held", "did not hold", "inconclusive")
DASH = "—"
#: Heading of each statistics table's metric (:data:`medirl.aggregate.SUMMARY_METRICS`).
METRIC_TITLES = {"ade": "ADE", "fde": "FDE", "ade_best20": f"ADE, {BEST_OF_20}", "fde_best20": f"FDE, {BEST_OF_20}",
                 "kde_nll": "KDE-NLL (nats)"}


def fmt(value, digits: int = 3) -> str:
    """Number for the page; NaN/None become an em dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)) or value is pd.NA:
        return DASH
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return f"{float(value):.{digits}f}"


def fmt_p(p) -> str:
    """p-value: three significant digits, '< 1e-300' style below float range."""
    if p is None or p is pd.NA or not math.isfinite(float(p)):
        return DASH
    p = float(p)
    return "< 1e-300" if p == 0 else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


def fmt_ci(mean, lo, hi, digits: int = 3) -> str:
    """'mean [lo, hi]'; an em dash unless all three are finite numbers."""
    if not all(isinstance(v, (int, float, np.floating)) and math.isfinite(float(v)) for v in (mean, lo, hi)):
        return DASH
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _comparison(r: pd.Series, ref: str) -> dict | None:
    """The paired comparison of one summary row with reference ``ref`` (None when not computed)."""
    p = f"vs_{ref}_"
    if p + "diff" not in r.index:
        return None
    return {"diff": fmt_ci(r[p + "diff"], r[p + "diff_lo"], r[p + "diff_hi"]),
            "p": fmt_p(r[p + "p_wilcoxon"]), "p_perm": fmt_p(r[p + "p_perm"]),
            "p_holm": fmt_p(r[p + "p_holm"]), "dz": fmt(r[p + "dz"], 2),
            "rbc": fmt(r[p + "rank_biserial"], 2),
            "direction": r[p + "direction"] if isinstance(r[p + "direction"], str) else DASH}


def _stats_rows(summary: pd.DataFrame, subset: str, metric: str, scope: ReportScope) -> list[dict]:
    """Rows of the statistics table for one subset and metric (n/a variants included)."""
    sel = summary[(summary["subset"] == subset) & (summary["metric"] == metric)]
    na = scope.not_applicable
    rows = []
    for dataset, split in scope.panels:
        g = sel[(sel["dataset"] == dataset) & (sel["split"] == split)].set_index("method")
        for m in scope.methods:
            base = {"panel": f"{dataset}/{split}", "method": m, "label": label(m)}
            if (dataset, m) in na:
                rows.append({**base, "na": na[(dataset, m)]})
                continue
            if m not in g.index or not math.isfinite(float(g.loc[m, "mean"])):
                continue
            r = g.loc[m]
            rows.append({**base, "na": None, "n_seeds": int(r["n_seeds"]), "n_windows": int(r["n_windows"]),
                         "mean": fmt_ci(r["mean"], r["ci_lo"], r["ci_hi"]),
                         **{ref: _comparison(r, ref) for ref in (scope.reference, ANCHOR)}})
    return rows


def _variant_rows(v: str, ade: pd.DataFrame, times: pd.DataFrame, scope: ReportScope,
                  fitted: pd.DataFrame | None = None) -> list[dict]:
    """Per panel: the variant's ADE with CI, the anchor's ADE, their difference, epochs and training time,
    and the blend weights its runs fitted there (``fitted``: :func:`medirl.report.tables.fitted_blend_table`)."""
    rows = []
    anchor = ANCHOR
    for dataset, split in scope.panels:
        if (dataset, v) in scope.not_applicable:
            rows.append({"panel": f"{dataset}/{split}", "na": scope.not_applicable[(dataset, v)]})
            continue
        g = ade[(ade["dataset"] == dataset) & (ade["split"] == split)].set_index("method")
        if v not in g.index:
            continue
        r = g.loc[v]
        t = times[(times["dataset"] == dataset) & (times["split"] == split) & (times["subset"] == scope.headline)
                  & (times["method"] == v)]
        f = (fitted[(fitted["dataset"] == dataset) & (fitted["split"] == split)
                    & (fitted["subset"] == scope.headline) & (fitted["method"] == v)]
             if fitted is not None else fitted)
        rows.append({
            "panel": f"{dataset}/{split}", "na": None, "ade": fmt_ci(r["mean"], r["ci_lo"], r["ci_hi"]),
            "anchor": fmt(g.loc[anchor, "mean"]) if anchor in g.index else DASH,
            "vs_anchor": fmt_ci(r.get(f"vs_{anchor}_diff"), r.get(f"vs_{anchor}_diff_lo"),
                                r.get(f"vs_{anchor}_diff_hi")),
            "epochs": fmt(float(t["epochs"].iloc[0]), 1) if len(t) else DASH,
            "seconds": fmt(float(t["train_seconds"].iloc[0]), 1) if len(t) else DASH,
            "weights": _weights(f) if f is not None and len(f) else DASH,
        })
    return rows


#: What each timing of :class:`~medirl.settings.PredictConfig` makes the deterministic forecast.
TIMING_WORDS = {
    "expected_moves": "the policy's expected path, placed along it by the observed step times the expected "
                      "number of non-stay moves",
    "median": "at each step the geometric median of its {draws} policy rollouts",
}


def forecast_words(predict: PredictConfig) -> str:
    """In words, what a variant's deterministic forecast is (its timing and constant-velocity blend)."""
    words = TIMING_WORDS[predict.timing].format(draws=predict.draws)
    if predict.fits_cv_blend:
        return (f"{words}, blended per step with constant velocity at a weight w that each run fits on its own "
                f"validation windows after training (cv_blend = fit: of w = {fmt_grid(GRID)}, the one with the lowest "
                f"validation ADE, ties to the smaller): (1 − w) × that forecast + w × constant velocity")
    if predict.cv_blend == 0:
        return words
    w = f"{predict.cv_blend:g}"
    return (f"{words}, blended per step with constant velocity at weight cv_blend = {w}: "
            f"(1 − {w}) × that forecast + {w} × constant velocity")


def fmt_grid(grid: Sequence[float]) -> str:
    """A grid of weights as '0, 0.05, …, 1' (its first two and last values)."""
    return f"{grid[0]:g}, {grid[1]:g}, …, {grid[-1]:g}" if len(grid) > 3 else ", ".join(f"{w:g}" for w in grid)


def _weights(fitted: pd.DataFrame) -> str:
    """The fitted weights of some runs, seed by seed: '0.45, 0.5 (seeds 0, 1)'."""
    fitted = fitted.sort_values("seed")
    weights = ", ".join(f"{w:g}" for w in fitted["cv_blend"])
    seeds = ", ".join(str(int(x)) for x in fitted["seed"])
    return f"{weights} (seed{'s' * (len(fitted) > 1)} {seeds})"


def _networks(fitted: pd.DataFrame, variant: str) -> str:
    """Whose network gave the deterministic forecast of some runs of ``variant``, seed by seed: 'own (seeds 0, 2);
    extended_king_moves (seed 1)'; '—' where they chose among none (``deterministic_from``, :mod:`medirl.choice`)."""
    chosen = fitted.dropna(subset=["deterministic_network"]).sort_values("seed")
    if chosen.empty:
        return "—"
    parts = []
    for name, g in chosen.groupby("deterministic_network", sort=False):
        seeds = ", ".join(str(int(x)) for x in g["seed"])
        parts.append(f"{'own' if name == variant else name} (seed{'s' * (len(g) > 1)} {seeds})")
    return "; ".join(parts)


def choice_sentence(fitted: pd.DataFrame, variant: str) -> str:
    """How often another entry's network gave ``variant``'s deterministic forecast in ``fitted``'s runs, and where;
    empty where the runs chose among no networks."""
    chosen = fitted.dropna(subset=["deterministic_network"])
    if chosen.empty:
        return ""
    other = chosen[chosen["deterministic_network"] != variant]
    if other.empty:
        return f" Every run's validation windows kept its own network's deterministic forecast ({len(chosen)} runs)."
    where = ", ".join(f"{d}/{s}" for (d, s), _ in other.groupby(["dataset", "split"], sort=True))
    names = ", ".join(sorted(set(other["deterministic_network"])))
    return (f" The deterministic forecast came from {names}'s network in {len(other)} of {len(chosen)} runs, "
            f"chosen on their validation windows ({where}).")


def _spread(weights: pd.Series) -> str:
    """'0.5' for one value, else 'min–max (median m)'."""
    lo, hi = float(weights.min()), float(weights.max())
    return f"{lo:g}" if lo == hi else f"{lo:g}–{hi:g} (median {float(weights.median()):g})"


def fitted_sentence(fitted: pd.DataFrame) -> str:
    """What one variant's fitted weights on one subset say across datasets: the one weight every run fitted,
    else per dataset its range, saying so where the datasets' weights differ."""
    by_dataset = {d: g["cv_blend"] for d, g in fitted.groupby("dataset", sort=True)}
    if fitted["cv_blend"].nunique() == 1:
        return f"Every run fitted w = {fitted['cv_blend'].iloc[0]:g}."
    spreads = "; ".join(f"{d} {_spread(w)}" for d, w in by_dataset.items())
    if len(by_dataset) > 1 and len({tuple(sorted(w)) for w in by_dataset.values()}) > 1:
        return f"The fitted weight differs between datasets: {spreads}."
    return f"The fitted weight varies between runs: {spreads}."


def _fitted_blend(fitted: pd.DataFrame, variant: str, scope: ReportScope) -> list[dict]:
    """Per subset of the page, the fitted weights of ``variant`` per split (seed by seed, with the validation
    ADE at the weight and at 0) and :func:`fitted_sentence`; empty for a variant that fitted nothing."""
    out = []
    mine = fitted[fitted["method"] == variant]
    for subset in _headline_first(scope):
        sel = mine[mine["subset"] == subset]
        if sel.empty:
            continue
        rows = []
        for dataset, split in scope.panels:
            g = sel[(sel["dataset"] == dataset) & (sel["split"] == split)]
            if len(g):
                rows.append({"panel": f"{dataset}/{split}", "weights": _weights(g), "network": _networks(g, variant),
                             "n_val": fmt(int(g["cv_blend_n_val"].max())),
                             "val_ade": fmt(float(g["cv_blend_val_ade"].mean())),
                             "val_ade_policy": fmt(float(g["cv_blend_val_ade_policy"].mean()))})
        out.append({"subset": subset, "rows": rows, "sentence": fitted_sentence(sel) + choice_sentence(sel, variant)})
    return out


def _variant_sections(summary: pd.DataFrame, times: pd.DataFrame, scope: ReportScope,
                      overrides: Mapping[str, Mapping], predict: Mapping[str, PredictConfig],
                      uris: Mapping[str, str], fitted: pd.DataFrame) -> list[dict]:
    """One section per variant: the settings it changes (``overrides``: :attr:`Study.overrides`; for an entry
    that extends another, that entry and its own changes), what its deterministic forecast is (``predict``),
    its two figures (numbered 2i+1, 2i+2), its rows and, where it fits its blend weight, the weights
    (``fitted``: :func:`medirl.report.tables.fitted_blend_table`)."""
    ade = summary[(summary["subset"] == scope.headline) & (summary["metric"] == "ade")]
    return [{"name": v, "label": label(v), "overrides": overrides[v], "parent": scope.parents.get(v),
             "changes": scope.changes.get(v), "forecast": forecast_words(predict[v]),
             "fits": predict[v].fits_cv_blend, "fitted": _fitted_blend(fitted, v, scope),
             "loss_fig": 2 * i + 1, "ade_fig": 2 * i + 2, "loss_uri": uris[f"loss_{v}"],
             "ade_uri": uris[f"ade_{v}"], "rows": _variant_rows(v, ade, times, scope, fitted)}
            for i, v in enumerate(scope.variants)]


def _rankings(ranking: pd.DataFrame) -> list[dict]:
    """The ranking sentence per (dataset, split); a dataset's headline is its mean over splits."""
    return [{"where": f"{dataset} ({'mean over its splits' if split == 'mean' else split})",
             "sentence": ranking_sentence(ranking, dataset, split),
             "headline": split == "mean" or ranking[ranking["dataset"] == dataset]["split"].nunique() == 1}
            for (dataset, split), _ in ranking.groupby(["dataset", "split"], sort=False)]


def _reproduction(repro: pd.DataFrame, ranking: pd.DataFrame) -> dict:
    """This run beside the published numbers: rows per (dataset, method) and our ranking per dataset."""
    rows = [{"dataset": r["dataset"], "n_splits": int(r["n_splits"]), "method": r["method"],
             "label": label(r["method"]), "ade": fmt(r["ade"]), "fde": fmt(r["fde"]),
             "nl_ade": fmt(r["nl_ade"]), "nl_fraction": fmt(100 * r["nl_fraction"], 1),
             "accuracy": fmt(100 * r["accuracy"], 1), "replication": fmt(REPLICATION_2024.get(r["method"]), 2)}
            for r in repro.to_dict("records")]
    our_rank = {}
    for dataset in sorted(ranking["dataset"].unique()):
        g = ranking[(ranking["dataset"] == dataset) & (ranking["kind"] == "variant")]
        if not len(g):  # a study of extensions and baselines only ranks none of the paper's variants
            continue
        split = "mean" if "mean" in set(g["split"]) else g["split"].iloc[0]
        our_rank[dataset] = ", ".join(label(m) for m in g[g["split"] == split]["method"])
    return {"fahad": FAHAD_2018, "repro_rows": rows, "our_rank": our_rank,
            "replication_ranking": ", ".join(label(m) for m in REPLICATION_2024_RANKING)}


def _cv_check(bench: pd.DataFrame) -> list[dict] | None:
    """The anchor's deterministic ETH/UCY numbers against the Social-GAN protocol's (None when it did not run)."""
    row = bench[(bench["method"] == ANCHOR) & (bench["forecast"] == "deterministic")]
    if not len(row):
        return None
    r = row.iloc[0]
    return [{"split": s, "ours": f"{fmt(r[f'{s}_ade'])} / {fmt(r[f'{s}_fde'])}",
             "expected": f"{CV_PROTOCOL[s][0]:.3f} / {CV_PROTOCOL[s][1]:.3f}",
             "match": _protocol_match(r[f"{s}_ade"], r[f"{s}_fde"], CV_PROTOCOL[s])}
            for s in ETH_UCY_SPLITS + ("mean",)]


def _protocol_match(ade: float, fde: float, expected: tuple[float, float]) -> str:
    """'yes' or 'NO' against the published pair, or 'not run' where the split was not scored (NaN)."""
    if not (math.isfinite(ade) and math.isfinite(fde)):
        return "not run"
    return "yes" if abs(ade - expected[0]) <= CV_PROTOCOL_TOLERANCE and abs(fde - expected[1]) <= CV_PROTOCOL_TOLERANCE else "NO"


def fmt_sd(mean, sd, digits: int = 3) -> str:
    """'mean ± sd' (the SD over seeds), or the mean alone when the SD is undefined (one seed)."""
    if isinstance(sd, (int, float, np.floating)) and math.isfinite(float(sd)) and math.isfinite(float(mean)):
        return f"{mean:.{digits}f} ± {sd:.{digits}f}"
    return fmt(mean, digits)


def _bench_cell(r: Mapping, split: str) -> str:
    """One benchmark cell: 'ADE / FDE' (m) or, on a KDE-NLL row, the KDE-NLL (nats), each ± its SD over seeds."""
    if r["forecast"] == KDE_NLL:
        return fmt_sd(r[f"{split}_kde_nll"], r[f"{split}_kde_nll_sd"], 2)
    return f"{fmt_sd(r[f'{split}_ade'], r[f'{split}_ade_sd'])} / {fmt_sd(r[f'{split}_fde'], r[f'{split}_fde_sd'])}"


def _benchmark(bench: pd.DataFrame, cfg: ReportConfig) -> dict:
    """The ETH/UCY benchmark rows (per split 'ADE / FDE', or KDE-NLL, ± SD over seeds), the published
    numbers and the anchor check."""
    rows = [{"label": label(r["method"]) + ("" if r["forecast"] == "deterministic" else f", {r['forecast']}"),
             "n_seeds": int(r["n_seeds"]), "cells": [_bench_cell(r, s) for s in ETH_UCY_SPLITS + ("mean",)]}
            for r in bench.to_dict("records")]
    return {"bench_rows": rows, "bench_splits": list(ETH_UCY_SPLITS) + ["mean"],
            "bench_subset": cfg.benchmark_subset, "bench_ran": not bench.empty, "published": PUBLISHED_ETH_UCY,
            "cv_check": _cv_check(bench)}


def _conditions(table: pd.DataFrame, scope: ReportScope) -> list[dict]:
    """Per :func:`medirl.conditions.condition_panels` panel: the bins, the windows in each, and per
    method (in the study's order) its mean ADE / FDE in each bin."""
    out = []
    for panel in condition_panels(table):
        rows = [{"label": label(m), "cells": [f"{fmt(panel.errors[m][b][0])} / {fmt(panel.errors[m][b][1])}"
                                             if b in panel.errors[m] else DASH for b in panel.bins]}
                for m in scope.methods if m in panel.errors]
        out.append({"dataset": panel.dataset, "factor": panel.factor.replace("_", " "), "meaning": panel.meaning,
                    "bins": list(panel.bins), "windows": list(panel.windows), "rows": rows})
    return out


#: What a reading of :func:`medirl.report.tables.parts_table` says, for the page.
PART_READINGS = {"lower": "lower without it", "higher": "higher without it", "inconclusive": "inconclusive",
                 "identical": "the same (the part does not act on it)"}


def _parts(parts: pd.DataFrame, scope: ReportScope) -> list[dict]:
    """Per variant of :func:`medirl.report.tables.parts_table` (an entry that extends another): what it changes,
    and per metric its reading, difference [CI] and detectable effect on each panel."""
    out = []
    for variant, g in parts.groupby("variant", sort=False):
        metrics = []
        for metric, m in g.groupby("metric", sort=False):
            cells = {f"{r['dataset']}/{r['split']}": {
                "reading": r["reading"], "words": PART_READINGS.get(r["reading"], r["reading"]),
                "diff": fmt_ci(r["diff"], r["diff_lo"], r["diff_hi"]), "mde": fmt(r["mde80"])}
                for r in m.to_dict("records")}
            metrics.append({"title": METRIC_TITLES[metric], "cells": [cells.get(p, {"reading": "not-run", "words": DASH,
                                                                                    "diff": DASH, "mde": DASH})
                                                                       for p in (f"{d}/{s}" for d, s in scope.panels)]})
        parent = g["parent"].iloc[0]
        out.append({"name": variant, "label": label(variant), "parent": parent, "parent_label": label(parent),
                    "changes": g["changes"].iloc[0], "metrics": metrics})
    return out


def _hypotheses(hypotheses: pd.DataFrame) -> list[dict]:
    """Per hypothesis: its verdict per panel and an overall count over the judged splits."""
    out = []
    for h in HYPOTHESES:
        g = hypotheses[hypotheses["variant"] == h.variant]
        cells = [{"panel": f"{r['dataset']}/{r['split']}", "verdict": r["verdict"],
                  "diff": fmt_ci(r["diff"], r["diff_lo"], r["diff_hi"]), "p_holm": fmt_p(r["p_holm"]),
                  "mde": fmt(r["mde80"])}
                 for r in g.to_dict("records")]
        judged = g[g["verdict"].isin(JUDGED)]
        counts = judged["verdict"].value_counts()
        overall = ("not tested" if judged.empty else
                   f"held in {counts.get('held', 0)}, did not hold in {counts.get('did not hold', 0)}, "
                   f"inconclusive in {counts.get('inconclusive', 0)} of {len(judged)} split(s)")
        out.append({"label": label(h.variant), "statement": h.statement, "expected": h.expected,
                    "overall": overall, "cells": cells})
    return out


def scene_section(pngs: Sequence[str | os.PathLike], cfg: ReportConfig) -> dict:
    """The scene figures' section: each PNG (named by its :data:`SCENE_FIGURES` stem) as a data URI with its caption."""
    figures = []
    for png in map(Path, pngs):
        if png.stem not in SCENE_FIGURES:
            raise ValueError(f"{png}: not a scene figure (expected one of {sorted(SCENE_FIGURES)})")
        figures.append({"uri": "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii"),
                        "caption": SCENE_FIGURES[png.stem]})
    return {"split": cfg.scene_figure_split, "figures": figures}


def _seed_notes(summary: pd.DataFrame) -> list[str]:
    """One :func:`medirl.stats.seed_count_note` per seed count; where subsets differ in it
    (config ``subset_seeds``), each note names its subsets."""
    subsets_by_count: dict[int, list[str]] = {}
    for subset, n in summary.dropna(subset=["n_seeds"]).groupby("subset", sort=False)["n_seeds"].max().items():
        subsets_by_count.setdefault(int(n), []).append(subset)
    if len(subsets_by_count) == 1:
        return [stats.seed_count_note(next(iter(subsets_by_count)))]
    return [stats.seed_count_note(n, where=f"The {', '.join(names)} subset{'s' * (len(names) > 1)}")
            for n, names in sorted(subsets_by_count.items())]


#: How the page names the windows a subset was scored on (``summary.csv`` column ``scored_on``).
SCORED_ON_WORDS = {"test": "test windows", "val": "validation windows of the training scenes (for choosing settings)"}


#: Window counts of the replication (Gupta & Gunukula 2024): the built-in ``seed_scale`` subset's.
REPLICATION = BUILTIN["seed_scale"]


def _subset_notes(subsets: Sequence[str], configs: Mapping[str, SubsetConfig]) -> list[str]:
    """Per subset the page covers: its window counts per split and which windows it scored
    (``configs``: :attr:`Study.subset_configs`), and whether it is the replication's size (a grid
    that small judges effects of about 0.1 m only)."""
    notes = []
    for name in subsets:
        sizes = configs[name]
        count = lambda n: "all" if n is None else str(n)  # noqa: E731
        text = (f"{name}: {count(sizes.train)} training, {count(sizes.val)} validation"
                + (f", {count(sizes.test)} test" if sizes.score_on == "test" else "")
                + f" windows per split, scored on {SCORED_ON_WORDS[sizes.score_on]}")
        if (sizes.train, sizes.test) == (REPLICATION.train, REPLICATION.test) and sizes.score_on == "test":
            text += f" (the replication's size: {REPLICATION.train} training and {REPLICATION.test} test windows)"
        notes.append(text)
    return notes


def _test_cap(sizes: SubsetConfig | None) -> int | None:
    """The most test windows per split a test-scored subset draws (None: every test window, or
    not scored on test): the benchmark is defined on every window, so a capped draw is a sample of it."""
    return sizes.test if sizes is not None and sizes.score_on == "test" else None


def page_context(*, summary: pd.DataFrame, scope: ReportScope, study: Study, tables: Mapping[str, pd.DataFrame],
                 table_files: Mapping[str, Path], uris: Mapping[str, str], config: Mapping, cfg: ReportConfig,
                 provenance: Mapping, scene: Mapping | None = None) -> dict:
    """The template's whole context (strings, lists and dicts of strings); ``config`` is printed as YAML,
    every other fact of the study is ``study``'s; ``scene`` is :func:`scene_section`'s."""
    scored_on = study.scored_on
    return {
        "title": "MEDIRL ablation study: results",
        "headline": scope.headline, "subsets": list(scope.subsets),
        "scored_on": {subset: SCORED_ON_WORDS[v] for subset, v in scored_on.items()},
        "headline_on_val": scored_on[scope.headline] == "val",
        "subset_notes": _subset_notes(scope.subsets, study.subset_configs),
        "bench_on_val": scored_on.get(cfg.benchmark_subset) == "val",
        "bench_test_cap": _test_cap(study.subset_configs.get(cfg.benchmark_subset)),
        "panels": [f"{d}/{s}" for d, s in scope.panels],
        "reference": scope.reference, "reference_label": label(scope.reference), "anchor": ANCHOR,
        "baselines": [{"name": b, "label": label(b)} for b in scope.baselines],
        "sampled_baselines": [{"name": b, "label": label(b), "note": baseline_note(scope.baseline_specs[b])}
                              for b in scope.sampled_baselines],
        "kde_samples": study.sampler["kde_samples"],
        "best_of_k": BEST_OF_K, "best_of_20": BEST_OF_20, "extension_note": EXTENSION_NOTE,
        "extensions": [{"name": v, "label": label(v), "forecast": forecast_words(study.variants[v].predict)}
                       for v in scope.variants if v in EXTENSIONS],
        "variants": _variant_sections(summary, tables["run_times"], scope, study.overrides,
                                      {v: study.variants[v].predict for v in scope.variants}, uris,
                                      tables["fitted_blend"]),
        "bench_fitted": [{"label": label(v), **f} for v in scope.variants
                         for f in _fitted_blend(tables["fitted_blend"], v, scope) if f["subset"] == cfg.benchmark_subset],
        "loss_all_uri": uris["loss_all"], "loss_all_fig": 2 * len(scope.variants) + 1,
        "diff_uris": [{"ref": label(ref), "uri": uris[f"diff_vs_{ref}"]} for ref in scope.references],
        "rankings": _rankings(tables["ranking"]),
        **_reproduction(tables["reproduction"], tables["ranking"]),
        "stats_tables": [{"subset": s, "metric": m, "title": METRIC_TITLES[m],
                          "rows": _stats_rows(summary, s, m, scope)}
                         for s in _headline_first(scope) for m in aggregate.SUMMARY_METRICS],
        "seed_notes": _seed_notes(summary),
        **_benchmark(tables["benchmark"], cfg),
        "conditions": _conditions(tables["conditions"], scope), "conditions_uri": uris["conditions"],
        "hypotheses": _hypotheses(tables["hypotheses"]),
        "parts": _parts(tables["parts"], scope), "parts_metrics": [METRIC_TITLES[m] for m in PART_METRICS],
        "na": [{"dataset": d, "variant": v, "label": label(v), "reason": r}
               for (d, v), r in scope.not_applicable.items()],
        "config_yaml": yaml.safe_dump(dict(config), sort_keys=False, default_flow_style=None, allow_unicode=True),
        "scene": dict(scene or scene_section((), cfg)),
        "prov": dict(provenance), "table_files": {k: str(p) for k, p in table_files.items()},
    }


def _headline_first(scope: ReportScope) -> list[str]:
    """The subsets, the headline first (the statistics tables' order)."""
    return [scope.headline] + [s for s in scope.subsets if s != scope.headline]


def render_page(context: Mapping, template: str | os.PathLike | None = None) -> str:
    """The HTML of ``context`` rendered with the package's template, or with the file ``template``."""
    loader = (jinja2.PackageLoader("medirl.report", "templates") if template is None
              else jinja2.FileSystemLoader(str(Path(template).parent)))
    env = jinja2.Environment(loader=loader, autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    return env.get_template(TEMPLATE if template is None else Path(template).name).render(**context)
