"""Job script of rule aggregate: per-window errors -> metrics.csv, summary.csv and splits.csv.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/aggregate.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.aggregate import aggregate_metrics, load_per_window, split_table, summary_table
from medirl.study import StatsConfig

if "snakemake" not in globals():
    snakemake = mock_snakemake("aggregate")

with job_logging(snakemake):
    cfg = StatsConfig.from_dict(snakemake.params.stats, where="stats")
    per_window = load_per_window(snakemake.params.errors)
    print(f"{len(snakemake.params.errors)} per-window error files, {len(per_window)} rows")
    scored_on = snakemake.params.scored_on  # subset -> test | val (config subsets.<name>.score_on)
    metrics = aggregate_metrics(per_window, out_csv=snakemake.output.metrics, scored_on=scored_on)
    summary_table(per_window, cfg, out_csv=snakemake.output.summary, scored_on=scored_on)
    split_table(metrics, out_csv=snakemake.output.splits)
