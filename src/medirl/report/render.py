"""The report's orchestrator: read the tables, settle the scope, draw, tabulate, render, write."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from medirl import aggregate
from medirl.conditions import study_conditions
from medirl.data.windows import SplitData, file_identity
from medirl.fileio import atomic_write
from medirl.report.config import ReportArtifacts, ReportConfig
from medirl.report.figures import draw_condition_figure, draw_figures
from medirl.report.inputs import load_histories, read_tables
from medirl.report.page import page_context, render_page, scene_section
from medirl.report.provenance import collect_provenance
from medirl.report.published import configured_labels, extension_family
from medirl.report.scope import report_scope, study_rows
from medirl.report.tables import derived_tables
from medirl.study import Cell, RunKey, Study, baseline_label


def render_report(
    *,
    study: Study,
    config: Mapping,
    metrics_csv: str | os.PathLike,
    summary_csv: str | os.PathLike,
    eval_files: Sequence[str | os.PathLike],
    loss_files: Sequence[str | os.PathLike],
    out_html: str | os.PathLike,
    assets_dir: str | os.PathLike,
    provenance: Mapping | None = None,
    report_cfg: ReportConfig | None = None,
    template: str | os.PathLike | None = None,
    scene_figures: Sequence[str | os.PathLike] = (),
    draws: Mapping[Cell, str | os.PathLike] | None = None,
    workers: int = 1,
) -> ReportArtifacts:
    """Render the report; returns the HTML path and the PNG/CSV files written to ``assets_dir``.

    ``study`` is the study the tables come from (:meth:`Study.from_config` of ``config``): its
    variants, baselines, subsets and splits, in its order, are what the page covers (rows of
    the tables outside it are left out), with its not-applicable cells, reference, subset sizes
    and statistics settings. ``config`` is the merged config, printed on the page as YAML.
    ``provenance`` is :func:`collect_provenance`'s dict (None = collected here without
    checksums or run times). ``template`` replaces the packaged template. ``scene_figures`` are
    the PNGs of rule scene_figures (:mod:`medirl.report.scene_figures`; file stems from
    :data:`~medirl.report.config.SCENE_FIGURES`), embedded as they are. ``draws`` are the window
    files of the benchmark subset's cells (rule draw), whose test windows give each window's
    conditions (:mod:`medirl.conditions`); without them the page says the breakdown did not run.
    ``workers``: processes that draw the figures (:func:`medirl.report.figures.draw_figures`).
    """
    cfg = report_cfg or ReportConfig()
    out_html, assets = Path(out_html), Path(assets_dir)
    assets.mkdir(parents=True, exist_ok=True)
    # The study's own baseline entries and variant labels name its methods on the page.
    labels = {**{name: baseline_label(name, b) for name, b in study.baselines.items()}, **study.labels}
    with configured_labels(labels, extension_family(study.parents)):
        metrics, summary = (study_rows(table, study) for table in read_tables(metrics_csv, summary_csv))
        scope = report_scope(summary, study, cfg)

        # Distributions are drawn for the headline subset only: read just those files.
        per_window = aggregate.load_per_window([f for f in eval_files if RunKey.from_eval_csv(f).subset == scope.headline])
        hist, runs = load_histories(loss_files)
        figures, uris = draw_figures(scope, summary, per_window, hist[hist["subset"] == scope.headline],
                                     study.stats.ci_level, assets, cfg.dpi, workers=workers)
        tables = derived_tables(summary, metrics, runs, scope, cfg, study.sampler["draws"], study.stats.ci_level)
        tables["conditions"] = _conditions(eval_files, draws or {}, cfg.benchmark_subset,
                                           study.scored_on.get(cfg.benchmark_subset, "test"))
        figures["conditions"] = assets / "conditions.png"
        uris["conditions"] = draw_condition_figure(tables["conditions"], scope, cfg.benchmark_subset,
                                                   figures["conditions"], cfg.dpi)
        table_files = {name: assets / f"{name}.csv" for name in tables}
        for name, df in tables.items():
            aggregate.write_csv(df, table_files[name])

        context = page_context(summary=summary, scope=scope, study=study, tables=tables, table_files=table_files,
                               uris=uris, config=config, cfg=cfg, scene=scene_section(scene_figures, cfg),
                               provenance=collect_provenance(config) if provenance is None else provenance)
        html = render_page(context, template)
    atomic_write(out_html, lambda tmp: tmp.write_text(html, encoding="utf-8"))
    return ReportArtifacts(html=out_html, figures=figures, tables=table_files)


def _conditions(eval_files: Sequence[str | os.PathLike], draws: Mapping[Cell, str | os.PathLike],
                subset: str, scored_on: str) -> pd.DataFrame:
    """:func:`medirl.conditions.study_conditions` of ``subset``'s per-window files on the windows its cells
    score (``scored_on``: ``test``, or ``val`` for a validation round)."""
    files = [f for f in eval_files if RunKey.from_eval_csv(f).subset == subset]
    cells = {cell: path for cell, path in draws.items() if cell.subset == subset}
    test_windows: dict[tuple[str, str], list] = {}
    for cell, path in cells.items():
        test_windows.setdefault((cell.dataset, cell.split), []).append(
            getattr(SplitData.load(path, identity=file_identity(cell)), scored_on))
    per_window = aggregate.load_per_window(files) if files and cells else pd.DataFrame()
    return study_conditions(per_window, test_windows)
