"""Job script of rule report: render results/report.html and its figure/table files.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/report.py``.
"""

from pathlib import Path

from _helpers import REPO_ROOT, job_logging, mock_snakemake
from medirl.report import ReportConfig, collect_provenance, render_report
from medirl.study import Study

if "snakemake" not in globals():
    snakemake = mock_snakemake("report")

with job_logging(snakemake):
    # Benchmarks of jobs finished in an earlier run may have been cleaned away;
    # the provenance lists the run times that exist.
    benchmarks = [b for b in snakemake.params.benchmarks if Path(b).is_file()]
    provenance = collect_provenance(
        snakemake.config,
        repo_dir=REPO_ROOT,
        checksum_files=snakemake.input.checksums,
        benchmark_files=benchmarks,
    )
    study = Study.from_config(snakemake.config)  # the grid the workflow ran (workflow/rules/common.smk's STUDY)
    report_cfg = ReportConfig.from_dict(snakemake.params.report, where="report")
    artifacts = render_report(
        study=study,
        config=snakemake.config,
        metrics_csv=snakemake.input.metrics,
        summary_csv=snakemake.input.summary,
        eval_files=snakemake.params.errors,
        loss_files=snakemake.params.losses,
        out_html=snakemake.output.html,
        assets_dir=snakemake.params.assets,
        provenance=provenance,
        report_cfg=report_cfg,
        scene_figures=snakemake.input.scene,
        draws=dict(zip(study.cells(), snakemake.input.draws, strict=True)),
        workers=snakemake.threads,  # the figures drawn side by side: the report is the study's last job
    )
    print(f"{artifacts.html}: {len(artifacts.figures)} figures, {len(artifacts.tables)} tables")
