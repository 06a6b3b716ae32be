"""The self-contained HTML report that mirrors the replication paper's Results section.

:func:`render_report` reads the study tables (``metrics.csv``, ``summary.csv`` from
:mod:`medirl.aggregate`), the per-window error files (for distributions) and the
training histories, draws the figures with seaborn/matplotlib (Agg backend), writes
every figure as a PNG and every derived table as a CSV next to the report (for
Snakemake's ``report()``), and renders the packaged ``templates/report.html.j2``
into one HTML file whose figures are base64 ``data:`` URIs and whose CSS is inline,
so it opens offline. Every number printed comes from ``metrics.csv``/``summary.csv``
or from a derived table written here; published numbers live in
:mod:`medirl.report.published`, labelled with their source.

Modules: ``config`` (settings, artifacts), ``published`` (published numbers,
hypotheses, display names), ``inputs`` (reading tables and histories), ``scope`` (what
the page covers, from the :class:`~medirl.study.Study`), ``tables`` (derived tables),
``figures``, ``provenance``, ``page`` (template context and rendering) and ``render``
(the orchestrator).
"""

from medirl.report.config import ReportArtifacts, ReportConfig
from medirl.report.inputs import load_histories, read_tables
from medirl.report.page import render_page
from medirl.report.provenance import collect_provenance
from medirl.report.published import label
from medirl.report.render import render_report
from medirl.report.scope import ReportScope, report_scope, study_rows
from medirl.report.tables import (benchmark_table, hypotheses_table, ranking_sentence, ranking_table,
                                  reproduction_table, run_time_table)

__all__ = [
    "ReportArtifacts", "ReportConfig", "ReportScope", "benchmark_table", "collect_provenance", "hypotheses_table",
    "label", "load_histories", "ranking_sentence", "ranking_table", "read_tables", "render_page", "render_report",
    "report_scope", "reproduction_table", "run_time_table", "study_rows",
]
