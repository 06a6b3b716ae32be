"""Aggregation over the grid and the HTML report."""

import dataclasses
import os

#: Captions of the outputs registered for `snakemake --report` (relative to this file).
CAPTIONS = "../../report/captions"
#: Folder of the report's figures (PNG) and derived tables (CSV).
REPORT_ASSETS = "results/report"


localrules:
    report,


rule aggregate:
    """One metrics row per (dataset, split, subset, method, seed), the summary
    statistics (CIs, paired tests against the original variant, constant velocity and each
    entry another one extends, Holm, effect size), and
    the per-split seed means with their seed spread (splits.csv)."""
    input:
        errors=eval_inputs(),
    output:
        # update(): Snakemake keeps the previous tables while the job runs and restores them
        # when it fails (a per-window file it cannot read does not leave the study without tables).
        metrics=report(
            update("results/tables/metrics.csv"),
            category="Tables",
            caption=f"{CAPTIONS}/metrics.rst",
        ),
        summary=report(
            update("results/tables/summary.csv"),
            category="Tables",
            caption=f"{CAPTIONS}/summary.rst",
        ),
        splits=report(
            update("results/tables/splits.csv"),
            category="Tables",
            caption=f"{CAPTIONS}/splits.rst",
        ),
    params:
        errors=eval_tables(),
        # Config stats, its references joined by each entry another one extends (medirl.study.Study.summary_stats).
        stats=dataclasses.asdict(STUDY.summary_stats),
        scored_on=dict(STUDY.scored_on),
    log:
        "logs/aggregate.log",
    benchmark:
        "benchmarks/aggregate.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/aggregate.py"


rule report:
    """The self-contained HTML report mirroring the paper's Results section, and its
    figures (PNG) and derived tables (CSV) for Snakemake's own --report."""
    input:
        metrics=rules.aggregate.output.metrics,
        summary=rules.aggregate.output.summary,
        errors=eval_inputs(),
        losses=train_inputs(),
        checksums=expand(rules.fetch_data.output.checksums, dataset=sorted(STUDY.dataset_names)),
        # The scene figures (workflow/rules/figures.smk), embedded in the page; none without a kept model.
        scene=lambda w: scene_figures(),
        # Every cell's windows, in the study's order: the report's benchmark subset's give each test
        # window's conditions (medirl.conditions).
        draws=[cell.draw_npz() for cell in STUDY.cells()],
    output:
        # update(): Snakemake keeps the previous page while the job runs and restores it
        # when the job fails (a failed rerun does not leave the study without a report).
        html=report(
            update("results/report.html"),
            category="Report",
            caption=f"{CAPTIONS}/report_html.rst",
        ),
        # The same figures and tables as PNG/CSV files, each registered for
        # Snakemake's own --report; every one exists after any finished run.
        loss=[
            report(
                f"{REPORT_ASSETS}/loss_{v}.png",
                category="Epoch training loss",
                labels={"variant": v},
                caption=f"{CAPTIONS}/loss_variant.rst",
            )
            for v in STUDY.run_variants
        ],
        ade=[
            report(
                f"{REPORT_ASSETS}/ade_{v}.png",
                category="Average displacement",
                labels={"variant": v},
                caption=f"{CAPTIONS}/ade_variant.rst",
            )
            for v in STUDY.run_variants
        ],
        loss_all=report(
            f"{REPORT_ASSETS}/loss_all.png",
            category="Epoch training loss",
            labels={"variant": "all"},
            caption=f"{CAPTIONS}/loss_all.rst",
        ),
        diff=[
            report(
                f"{REPORT_ASSETS}/diff_vs_{ref}.png",
                category="Paired differences",
                labels={"reference": ref},
                caption=f"{CAPTIONS}/diff.rst",
            )
            for ref in STUDY.references
        ],
        tables=[
            report(
                f"{REPORT_ASSETS}/{name}.csv",
                category="Tables",
                labels={"table": name},
                caption=f"{CAPTIONS}/{name}.rst",
            )
            for name in ("ranking", "hypotheses", "parts", "benchmark", "reproduction", "run_times",
                         "fitted_blend", "conditions")
        ],
        conditions=report(
            f"{REPORT_ASSETS}/conditions.png",
            category="Where methods win and lose",
            caption=f"{CAPTIONS}/conditions_figure.rst",
        ),
    params:
        errors=eval_tables(),
        losses=loss_tables(),
        assets=lambda w, output: os.path.dirname(output.loss_all),
        report=config["report"],
        benchmarks=upstream_benchmarks(),
    log:
        "logs/report.log",
    benchmark:
        "benchmarks/report.tsv"
    threads: 2  # its figures drawn in two processes (medirl.report.figures.draw_figures); nothing runs beside it
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/report.py"
