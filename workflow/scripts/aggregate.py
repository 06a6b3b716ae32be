"""Job script of rule aggregate: per-window errors -> metrics.csv and summary.csv.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/aggregate.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.stats import StatsConfig, aggregate_metrics, load_per_window, summary_table

if "snakemake" not in globals():
    snakemake = mock_snakemake("aggregate")

with job_logging(snakemake):
    cfg = StatsConfig.from_dict(snakemake.params.stats, where="stats")
    per_window = load_per_window(snakemake.params.errors)
    print(f"{len(snakemake.params.errors)} per-window error files, {len(per_window)} rows")
    aggregate_metrics(per_window, out_csv=snakemake.output.metrics)
    summary_table(per_window, cfg, out_csv=snakemake.output.summary)
