# Default Snakemake profile: used automatically unless --profile names another
# (the SLURM profile is workflow/profiles/slurm).
#
# Rerun triggers stay at Snakemake's default (mtime, params, input, software-env,
# code): a job's params are only what its results depend on (a train job: its own
# variant's resolved settings and subset), so adding or editing one ablation
# re-runs that ablation only, while editing `base` re-runs every variant, as it must.

# A job that was interrupted leaves outputs that are not trusted: redo it.
rerun-incomplete: true
# Print the log of a failed job (the scripts write their traceback there).
show-failed-logs: true
