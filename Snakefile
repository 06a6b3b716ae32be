"""medirl: the MEDIRL ablation study as a Snakemake workflow.

Fan-out: dataset split x ablation variant x seed x data subset, all from the
config (config/config.yaml; overlay a smaller or larger study with
``--configfile config/quick.yaml`` or ``config/full.yaml``).  The rules live in
workflow/rules/, the thin job scripts in workflow/scripts/, and every piece of
method logic in the ``medirl`` package.
"""

from snakemake.utils import min_version, validate

from medirl.study import drop_removed_entries

min_version("9.0")


# The dataset definitions are kept in their own file (shared with the
# `python -m medirl` CLI); the study config and any --configfile overlay are
# deep-merged on top of them, in this order.
configfile: "config/datasets.yaml"
configfile: "config/config.yaml"


# Overlays are deep-merged, so an overlay removes an inherited subset,
# ablation, subset_variants or subset_seeds entry by setting it to null
# (config/quick.yaml does this for subsets).
drop_removed_entries(config)

# Unknown keys and typos anywhere in the config are errors
# (additionalProperties: false throughout the schema).
validate(config, "workflow/schemas/config.schema.yaml")


# Front page of `snakemake --report results/snakemake_report.zip`.
report: "report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/models.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/figures.smk"


rule all:
    input:
        "results/report.html",
        "results/tables/metrics.csv",
        "results/tables/summary.csv",
    default_target: True
