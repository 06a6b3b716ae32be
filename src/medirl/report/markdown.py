"""Markdown tables of a finished study (docs/results.md is their output).

``python -m medirl.report.markdown`` prints, from ``results/tables/splits.csv``
(:func:`medirl.aggregate.split_table`), one table per (dataset, subset) and kind of cell: a row
per method, a column per split and one for the mean over the dataset's splits, each cell the
mean over seeds with ``± sd`` (the standard deviation over seeds) where the subset ran more
than one seed. The kinds (``--cell``, all by default): the deterministic forecast's
``ADE / FDE``, the clustered and the raw best-of-20 ``ADE / FDE`` and the KDE-NLL. From the
report's ``hypotheses.csv`` (:func:`medirl.report.tables.hypotheses_table`; read where it
exists) it adds the verdicts with the difference's CI and the effect the study could detect, from its
``parts.csv`` (:func:`medirl.report.tables.parts_table`) what the extension's parts do in the same form,
from its ``fitted_blend.csv`` the blend weights the runs fitted on their validation windows, and
from its ``conditions.csv`` (:mod:`medirl.conditions`) each method's errors by window condition::

    python -m medirl.report.markdown                      # results/tables/splits.csv, every kind
    python -m medirl.report.markdown --splits other/results/tables/splits.csv --cell deterministic
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from medirl.conditions import condition_panels
from medirl.report.scope import panels
from medirl.settings import BEST_OF_K

#: The metrics a cell shows (joined by " / "), by the name ``--cell`` takes, in the order printed.
CELL_METRICS = {"deterministic": ("ade", "fde"), "best20": ("ade_best20", "fde_best20"),
                "best20_raw": ("ade_best20_raw", "fde_best20_raw"), "kde_nll": ("kde_nll",)}

#: What each kind of cell is, for the table's heading.
CELL_TITLES = {"deterministic": "deterministic forecast, ADE / FDE (m)",
               "best20": f"best-of-{BEST_OF_K}, clustered draws, ADE / FDE (m)",
               "best20_raw": f"best-of-{BEST_OF_K}, raw draws, ADE / FDE (m)",
               "kde_nll": "KDE-NLL (nats; Trajectron++ definition)"}


def _value(row: pd.Series, metric: str) -> str:
    """``0.123`` or ``0.123 ± 0.004`` (the seed spread, where there is one)."""
    mean, sd = row[metric], row.get(f"{metric}_sd", math.nan)
    if not math.isfinite(mean):
        return "—"
    return f"{mean:.3f}" if not math.isfinite(sd) else f"{mean:.3f} ± {sd:.3f}"


def split_markdown(splits: pd.DataFrame, dataset: str, subset: str, methods: Sequence[str] | None = None,
                   cell: str = "deterministic") -> str:
    """One dataset's and subset's table of ``splits.csv``: methods × (splits, ``mean``), cells the
    :data:`CELL_METRICS` of ``cell``; a method without that metric (a deterministic one's best-of-20)
    has no row."""
    sel = splits[(splits["dataset"] == dataset) & (splits["subset"] == subset)]
    if sel.empty:
        raise ValueError(f"splits.csv: no rows for dataset {dataset!r}, subset {subset!r}")
    order = [s for _, s in panels(sel[sel["split"] != "mean"])] + (["mean"] if (sel["split"] == "mean").any() else [])
    shown = CELL_METRICS[cell]
    names = list(methods) if methods else list(dict.fromkeys(sel["method"]))
    lines = [f"| method | {' | '.join(order)} |", "|---" * (len(order) + 1) + "|"]
    for method in names:
        rows = sel[sel["method"] == method].set_index("split")
        if rows.empty or not any(math.isfinite(v) for v in rows[shown[0]]):
            continue
        cells = [" / ".join(_value(rows.loc[s], m) for m in shown) if s in rows.index else "—" for s in order]
        lines.append(f"| {method} | {' | '.join(cells)} |")
    return "\n".join(lines)


def _comparison_cells(rows: pd.DataFrame, word: str) -> dict[str, str]:
    """Panel (``dataset/split``) -> "word: difference [CI], detectable effect" of paired-comparison rows
    (``hypotheses.csv``, ``parts.csv``), the word alone where there is no difference."""
    cells = {}
    for r in rows.to_dict("records"):
        text = r[word]
        if math.isfinite(r.get("diff", math.nan)):
            text += f": {r['diff']:+.3f} [{r['diff_lo']:+.3f}, {r['diff_hi']:+.3f}], detectable {r['mde80']:.3f}"
        cells[f"{r['dataset']}/{r['split']}"] = text
    return cells


def hypotheses_markdown(hypotheses: pd.DataFrame) -> str:
    """The verdicts of ``hypotheses.csv``: a row per variant, a cell per split (verdict, difference, detectable)."""
    order = [f"{d}/{s}" for d, s in panels(hypotheses)]
    lines = [f"| variant (predicted vs original) | {' | '.join(order)} |", "|---" * (len(order) + 1) + "|"]
    for variant, g in hypotheses.groupby("variant", sort=False):
        cells = _comparison_cells(g, "verdict")
        lines.append(f"| {variant} ({g['expected'].iloc[0]}) | {' | '.join(cells.get(p, '—') for p in order)} |")
    return "\n".join(lines)


#: How a metric of the extension's parts table (``parts.csv``) is named in its heading.
PART_TITLES = {"ade": "ADE (m)", "fde": "FDE (m)", "ade_best20": f"best-of-{BEST_OF_K} ADE, clustered (m)",
               "kde_nll": "KDE-NLL (nats)"}


def parts_markdown(parts: pd.DataFrame) -> list[tuple[str, str]]:
    """The report's ``parts.csv`` (:func:`medirl.report.tables.parts_table`): per metric, a row per entry that
    extends another (its difference to that entry), a cell per split (reading, difference [CI], detectable)."""
    out = []
    order = [f"{d}/{s}" for d, s in panels(parts)]
    for metric, g in parts.groupby("metric", sort=False):
        lines = [f"| entry − the entry it extends | {' | '.join(order)} |", "|---" * (len(order) + 1) + "|"]
        for variant, v in g.groupby("variant", sort=False):
            cells = _comparison_cells(v, "reading")
            changes = v["changes"].iloc[0]
            lines.append(f"| {variant} ({v['parent'].iloc[0]} with {changes}) | "
                         f"{' | '.join(cells.get(p, '—') for p in order)} |")
        out.append((f"What the extension's parts do: {PART_TITLES.get(metric, metric)}, subset {g['subset'].iloc[0]}",
                    "\n".join(lines)))
    return out


def fitted_markdown(fitted: pd.DataFrame) -> str:
    """The report's ``fitted_blend.csv`` (:func:`medirl.report.tables.fitted_blend_table`): a row per (method,
    subset, split), the weights its seeds fitted and the validation ADE at the weight and at 0."""
    lines = ["| method | subset | split | fitted w (by seed) | validation ADE at w (m) | at w = 0 (m) | "
             "deterministic forecast's network (by seed) |",
             "|---|---|---|---|---|---|---|"]
    for (method, subset, dataset, split), g in fitted.groupby(["method", "subset", "dataset", "split"]):
        g = g.sort_values("seed")
        weights = ", ".join(f"{w:g}" for w in g["cv_blend"])
        networks = ", ".join("—" if not isinstance(n, str) else "own" if n == method else n
                             for n in g.get("deterministic_network", [None] * len(g)))
        lines.append(f"| {method} | {subset} | {dataset}/{split} | {weights} | {g['cv_blend_val_ade'].mean():.3f} | "
                     f"{g['cv_blend_val_ade_policy'].mean():.3f} | {networks} |")
    return "\n".join(lines)


def conditions_markdown(table: pd.DataFrame) -> list[tuple[str, str]]:
    """The report's ``conditions.csv`` (:mod:`medirl.conditions`): per dataset (its splits pooled) and
    factor, a table of methods × bins, cells ``ADE / FDE`` and a row of the windows per bin."""
    out = []
    for panel in condition_panels(table):
        lines = [f"| method | {' | '.join(panel.bins)} |", "|---" * (len(panel.bins) + 1) + "|",
                 f"| windows | {' | '.join(map(str, panel.windows))} |"]
        for method, by_bin in panel.errors.items():
            cells = [f"{by_bin[b][0]:.3f} / {by_bin[b][1]:.3f}" if b in by_bin else "—" for b in panel.bins]
            lines.append(f"| {method} | {' | '.join(cells)} |")
        title = panel.factor.replace("_", " ")
        out.append((f"{panel.dataset}, where methods win and lose: {title} ({panel.meaning}), ADE / FDE (m)",
                    "\n".join(lines)))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m medirl.report.markdown", description=__doc__.split("\n\n")[0])
    parser.add_argument("--splits", default="results/tables/splits.csv", help="splits.csv of a finished study")
    parser.add_argument("--hypotheses", default="results/report/hypotheses.csv",
                        help="the report's hypotheses.csv (left out when the file does not exist)")
    parser.add_argument("--conditions", default="results/report/conditions.csv",
                        help="the report's conditions.csv (left out when the file does not exist)")
    parser.add_argument("--parts", default="results/report/parts.csv",
                        help="the report's parts.csv, what the extension's parts do (left out when the file does "
                             "not exist or has no rows)")
    parser.add_argument("--fitted", default="results/report/fitted_blend.csv",
                        help="the report's fitted_blend.csv, the cv_blend weights fitted per run (left out when "
                             "the file does not exist or has no rows)")
    parser.add_argument("--cell", choices=list(CELL_METRICS), action="append",
                        help="which kind of cell to print (repeatable; default: every kind)")
    args = parser.parse_args(argv)
    splits = pd.read_csv(args.splits)
    for (dataset, subset, scored_on), _ in splits.groupby(["dataset", "subset", "scored_on"], sort=False):
        for cell in args.cell or list(CELL_METRICS):
            print(f"\n### {dataset}, subset {subset} (scored on {scored_on}): {CELL_TITLES[cell]}\n")
            print(split_markdown(splits, dataset, subset, cell=cell))
    if Path(args.hypotheses).is_file():
        print("\n### Hypotheses\n")
        print(hypotheses_markdown(pd.read_csv(args.hypotheses)))
    if Path(args.parts).is_file():
        for title, table in parts_markdown(pd.read_csv(args.parts, keep_default_na=False, na_values=[""])):
            print(f"\n### {title}\n")
            print(table)
    if Path(args.fitted).is_file() and len(fitted := pd.read_csv(args.fitted)):
        print("\n### cv_blend fitted on each run's validation windows\n")
        print(fitted_markdown(fitted))
    if Path(args.conditions).is_file():
        for title, table in conditions_markdown(pd.read_csv(args.conditions, keep_default_na=False,
                                                            na_values=[""])):
            print(f"\n### {title}\n")
            print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
