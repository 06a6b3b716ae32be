"""The study grid: which jobs exist, derived from the config alone.

Everything here runs when the DAG is built, so a bad dataset entry, a split
that the dataset does not define or an ablation with an unknown setting is an
error naming its config key before any job starts.
"""

import os
import re

from medirl.data.config import load_datasets
from medirl.variant import not_applicable_reason, resolve_variant

#: Baseline methods; each is scored on the very windows the models are scored on.
BASELINES = ("cv", "linear")
#: The variant every ablation is compared with (and against which it can be void).
REFERENCE = "original"

DATASETS = load_datasets(config["datasets"], where="datasets")

# (dataset, split) pairs of the study, in config order.
SPLITS = []
for _dataset, _split_names in config["splits"].items():
    if _dataset not in DATASETS:
        raise ValueError(
            f"splits.{_dataset}: no such dataset; defined under datasets: {sorted(DATASETS)}"
        )
    for _split in _split_names:
        if _split not in DATASETS[_dataset].splits:
            raise ValueError(
                f"splits.{_dataset}: split {_split!r} is not defined in "
                f"datasets.{_dataset}.splits ({sorted(DATASETS[_dataset].splits)})"
            )
        SPLITS.append((_dataset, _split))
if not SPLITS:
    raise ValueError("splits: the study selects no dataset split")

# Each variant is base settings + its overrides, resolved (and so validated) here.
VARIANT_SETTINGS = {
    name: {**config["base"], **overrides} for name, overrides in config["ablations"].items()
}
VARIANTS = {
    name: resolve_variant(config["base"], overrides, where=f"ablations.{name}")
    for name, overrides in config["ablations"].items()
}
for _name in VARIANTS:
    if _name in BASELINES:
        raise ValueError(f"ablations.{_name}: the name is taken by a baseline method")

SUBSETS = config["subsets"]
SEEDS = config["seeds"]


def skip_reason(dataset, variant):
    """Why ``variant`` is not run on ``dataset`` (None: it runs).

    The height z is used where the data has it (``Variant.for_data``), so on
    data without z an ablation that only removes z is the reference model
    itself: it is left out of the DAG and reported as not applicable.
    """
    return not_applicable_reason(variant, VARIANTS, REFERENCE, DATASETS[dataset].has_z, dataset)


def variant_applies(dataset, variant):
    """True when ``variant`` runs on ``dataset``."""
    return skip_reason(dataset, variant) is None


#: Variants left out of the DAG, passed to the report as "not applicable".
NOT_APPLICABLE = [
    {"dataset": dataset, "variant": variant, "reason": skip_reason(dataset, variant)}
    for dataset in dict.fromkeys(d for d, _ in SPLITS)
    for variant in VARIANTS
    if not variant_applies(dataset, variant)
]


def dataset_entry(dataset):
    """A dataset's config entry without its free-text description: editing the
    description must not re-cut the windows (and so re-run the study)."""
    return {k: v for k, v in config["datasets"][dataset].items() if k != "description"}


def dataset_files(dataset):
    """Path -> SHA-256 of a dataset's published files (root-relative, under its root)."""
    entry = config["datasets"][dataset]
    return {f"{entry['root']}/{f['path']}": f["sha256"] for f in entry["files"]}


def _alternatives(names):
    """Wildcard regex matching exactly one of ``names``."""
    return "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))


wildcard_constraints:
    dataset=_alternatives(DATASETS),
    split=_alternatives({s for _, s in SPLITS} | {s for d in DATASETS.values() for s in d.splits}),
    subset=_alternatives(SUBSETS),
    variant=_alternatives(VARIANTS),
    method=_alternatives(set(VARIANTS) | set(BASELINES)),
    seed=r"\d+",


def study_cells():
    """Every (dataset, split, subset, seed) of the grid."""
    return [
        dict(dataset=d, split=s, subset=subset, seed=seed)
        for d, s in SPLITS
        for subset in SUBSETS
        for seed in SEEDS
    ]


def model_runs():
    """Every (dataset, split, subset, variant, seed) that is trained and evaluated."""
    return [
        dict(cell, variant=variant)
        for cell in study_cells()
        for variant in VARIANTS
        if variant_applies(cell["dataset"], variant)
    ]


#: Variants with at least one model run (a variant that needs z runs nowhere without z data).
RUN_VARIANTS = [v for v in VARIANTS if any(r["variant"] == v for r in model_runs())]

LOSSES_CSV = "results/train/{dataset}/{split}/{subset}/{variant}/seed{seed}/losses.csv"
EVAL_CSV = "results/eval/{dataset}/{split}/{subset}/{method}/seed{seed}.csv"


def eval_tables():
    """Per-window error tables of every method run in the study (models and baselines)."""
    models = [EVAL_CSV.format(method=r["variant"], **r) for r in model_runs()]
    baselines = [EVAL_CSV.format(method=m, **c) for c in study_cells() for m in BASELINES]
    return baselines + models


def loss_tables():
    """Training histories (losses.csv) of every model run."""
    return [LOSSES_CSV.format(**r) for r in model_runs()]


def upstream_benchmarks():
    """Benchmark TSVs of every job the report summarises (run times in its provenance)."""
    out = expand(rules.fetch_data.benchmark, dataset=sorted({d for d, _ in SPLITS}))
    out += [rules.prepare_windows.benchmark.format(dataset=d, split=s) for d, s in SPLITS]
    out += [rules.baseline.benchmark.format(**c) for c in study_cells()]
    out += [rules.train.benchmark.format(**r) for r in model_runs()]
    out += [rules.evaluate.benchmark.format(**r) for r in model_runs()]
    return out + [rules.aggregate.benchmark]
