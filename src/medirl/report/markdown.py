"""Markdown tables of a finished study, for a README or a closing note.

``python -m medirl.report.markdown`` prints, from ``results/tables/splits.csv``
(:func:`medirl.aggregate.split_table`), one table per (dataset, subset): a row per method, a
column per split and one for the mean over the dataset's splits, each cell
``ADE / FDE`` as the mean over seeds, with ``± sd`` (the standard deviation over seeds)
where the subset ran more than one seed; and from the report's ``hypotheses.csv``
(:func:`medirl.report.tables.hypotheses_table`) the verdicts with the difference's CI
and the effect the study could detect::

    python -m medirl.report.markdown --splits results/tables/splits.csv \\
        --hypotheses results/report/hypotheses.csv --cell deterministic --cell best20
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import pandas as pd

from medirl.report.scope import panels

#: Metric pairs a cell can show, by the name ``--columns`` takes.
CELL_METRICS = {"deterministic": ("ade", "fde"), "best20": ("ade_best20", "fde_best20"),
                "best20_raw": ("ade_best20_raw", "fde_best20_raw")}


def _value(row: pd.Series, metric: str) -> str:
    """``0.123`` or ``0.123 ± 0.004`` (the seed spread, where there is one)."""
    mean, sd = row[metric], row.get(f"{metric}_sd", math.nan)
    if not math.isfinite(mean):
        return "—"
    return f"{mean:.3f}" if not math.isfinite(sd) else f"{mean:.3f} ± {sd:.3f}"


def split_markdown(splits: pd.DataFrame, dataset: str, subset: str, methods: Sequence[str] | None = None,
                   cell: str = "deterministic") -> str:
    """One dataset's and subset's table of ``splits.csv``: methods × (splits, ``mean``), cells ``ADE / FDE``."""
    sel = splits[(splits["dataset"] == dataset) & (splits["subset"] == subset)]
    if sel.empty:
        raise ValueError(f"splits.csv: no rows for dataset {dataset!r}, subset {subset!r}")
    order = [s for _, s in panels(sel[sel["split"] != "mean"])] + (["mean"] if (sel["split"] == "mean").any() else [])
    first, second = CELL_METRICS[cell]
    names = list(methods) if methods else list(dict.fromkeys(sel["method"]))
    lines = [f"| method | {' | '.join(order)} |", "|---" * (len(order) + 1) + "|"]
    for method in names:
        rows = sel[sel["method"] == method].set_index("split")
        if rows.empty or not any(math.isfinite(v) for v in rows[first]):
            continue
        cells = [f"{_value(rows.loc[s], first)} / {_value(rows.loc[s], second)}" if s in rows.index else "—"
                 for s in order]
        lines.append(f"| {method} | {' | '.join(cells)} |")
    return "\n".join(lines)


def hypotheses_markdown(hypotheses: pd.DataFrame) -> str:
    """The verdicts of ``hypotheses.csv``: a row per variant, a cell per split (verdict, difference, detectable)."""
    order = [f"{d}/{s}" for d, s in panels(hypotheses)]
    lines = [f"| variant (predicted vs original) | {' | '.join(order)} |", "|---" * (len(order) + 1) + "|"]
    for variant, g in hypotheses.groupby("variant", sort=False):
        cells = {}
        for r in g.to_dict("records"):
            text = r["verdict"]
            if math.isfinite(r.get("diff", math.nan)):
                text += (f": {r['diff']:+.3f} [{r['diff_lo']:+.3f}, {r['diff_hi']:+.3f}], "
                         f"detectable {r['mde80']:.3f}")
            cells[f"{r['dataset']}/{r['split']}"] = text
        lines.append(f"| {variant} ({g['expected'].iloc[0]}) | {' | '.join(cells.get(p, '—') for p in order)} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m medirl.report.markdown", description=__doc__.split("\n\n")[0])
    parser.add_argument("--splits", default="results/tables/splits.csv", help="splits.csv of a finished study")
    parser.add_argument("--hypotheses", default=None, help="the report's hypotheses.csv (optional)")
    parser.add_argument("--cell", choices=sorted(CELL_METRICS), action="append",
                        help="which metric pair the cells show (repeatable; default: deterministic)")
    args = parser.parse_args(argv)
    splits = pd.read_csv(args.splits)
    for (dataset, subset, scored_on), _ in splits.groupby(["dataset", "subset", "scored_on"], sort=False):
        for cell in args.cell or ["deterministic"]:
            print(f"\n### {dataset}, subset {subset} (scored on {scored_on}), {cell}: ADE / FDE (m)\n")
            print(split_markdown(splits, dataset, subset, cell=cell))
    if args.hypotheses:
        print("\n### Hypotheses\n")
        print(hypotheses_markdown(pd.read_csv(args.hypotheses)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
