"""Aggregation over the grid and the HTML report."""


localrules:
    report,


rule aggregate:
    """One metrics row per (dataset, split, subset, method, seed), and the summary
    statistics (CIs, paired tests against the original variant, Holm, effect size)."""
    input:
        errors=eval_tables(),
    output:
        metrics=report(
            "results/tables/metrics.csv",
            category="Tables",
            caption="../report/metrics.rst",
        ),
        summary=report(
            "results/tables/summary.csv",
            category="Tables",
            caption="../report/summary.rst",
        ),
    params:
        stats=config["stats"],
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
        errors=eval_tables(),
        losses=loss_tables(),
        checksums=expand(rules.fetch_data.output.checksums, dataset=sorted({d for d, _ in SPLITS})),
    output:
        html=report(
            "results/report.html",
            category="Report",
            caption="../report/report.rst",
        ),
        # Every file in it exists after any finished run (render_report writes them all).
        assets=report(
            directory("results/report"),
            patterns=["{name}.png", "{name}.csv"],
            category="Figures and tables",
            labels={"name": "{name}"},
            caption="../report/assets.rst",
        ),
    params:
        not_applicable=NOT_APPLICABLE,
        report=config["report"],
        benchmarks=upstream_benchmarks(),
    log:
        "logs/report.log",
    benchmark:
        "benchmarks/report.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/report.py"
