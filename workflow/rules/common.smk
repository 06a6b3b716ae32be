"""The study grid: which jobs exist, from medirl.study.Study (the one definition).

Everything here runs when the DAG is built, so a bad dataset entry, a split
that the dataset does not define or an ablation with an unknown setting is an
error naming its config key before any job starts.
"""

import re

from medirl.study import Cell, RunKey, Study

STUDY = Study.from_config(config)

#: Wildcard patterns of one model run ({variant} is its method) and of one cell.
MODEL_RUN = RunKey.wildcards(method="{variant}")
CELL = Cell.wildcards()


def dataset_entry(dataset):
    """A dataset's config entry without its free-text description: editing the
    description must not re-cut the windows (and so re-run the study)."""
    return {k: v for k, v in config["datasets"][dataset].items() if k != "description"}


def dataset_files(dataset):
    """Path (relative to the data dir) -> SHA-256 of a dataset's published files, scene maps included."""
    return STUDY.datasets[dataset].checksums()


def _alternatives(names):
    """Wildcard regex matching exactly one of ``names``."""
    return "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))


wildcard_constraints:
    dataset=_alternatives(STUDY.datasets),
    split=_alternatives({s for d in STUDY.datasets.values() for s in d.splits}),
    subset=_alternatives(STUDY.subsets),
    variant=_alternatives(STUDY.variants),
    method=_alternatives(set(STUDY.variants) | set(STUDY.baselines)),
    seed=r"\d+",


def subset_sizes(wildcards):
    """The ``{subset}``'s sizes (config ``subsets``), a job's ``params.subset``."""
    return STUDY.subsets[wildcards.subset]


def kept_constraints():
    """Wildcard constraints matching exactly the runs whose checkpoint is kept (config keep_models)."""
    keep = STUDY.keep_models
    return {
        "variant": _alternatives(keep.variants or STUDY.variants),
        "subset": _alternatives(keep.subsets or STUDY.subsets),
        "seed": _alternatives(map(str, keep.seeds or STUDY.every_seed)),
    }


def eval_tables():
    """Per-window error tables of every method run in the study (models and baselines)."""
    return [run.eval_csv() for run in STUDY.runs()]


def loss_tables():
    """Training histories (losses.csv) of every model run."""
    return [f"{run.train_dir()}/losses.csv" for run in STUDY.model_runs()]


def upstream_benchmarks():
    """Benchmark TSVs of every job the report summarises (run times in its provenance)."""
    out = expand(rules.fetch_data.benchmark, dataset=sorted(STUDY.dataset_names))
    out += [rules.prepare_windows.benchmark.format(dataset=d, split=s) for d, s in STUDY.splits]
    out += [cell.benchmark(rule) for rule in ("draw", "baseline") for cell in STUDY.cells()]
    out += [run.benchmark("model") for run in STUDY.model_runs()]
    return out + [rules.aggregate.benchmark]
