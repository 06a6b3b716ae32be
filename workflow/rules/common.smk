"""The study grid: which jobs exist, from medirl.study.Study (the one definition).

Everything here runs when the DAG is built, so a bad dataset entry, a split
that the dataset does not define or an ablation with an unknown setting is an
error naming its config key before any job starts.
"""

import json
import os
import re
from concurrent.futures import ThreadPoolExecutor

from medirl.data.fetch import DataFetchError, resolve_mirror
from medirl.data.preflight import entry_problems, verified_checksums
from medirl.data.windows import file_identity, window_file_problem
from medirl.fileio import rebuild_advice
from medirl.footprint import MODEL_JOB_MEM_MB
from medirl.layout import DatasetKey, SplitKey
from medirl.study import Cell, ModelJob, RunKey, Study

STUDY = Study.from_config(config)

#: Wildcard patterns of one dataset, one split, one model job (a variant on every seed of a
#: subset), one cell and one baseline run (a ``{baseline}`` wildcard, so that the model rules'
#: ``{method}`` never matches it).
DATASET = DatasetKey.wildcards()
SPLIT = SplitKey.wildcards()
MODEL_JOB = ModelJob.wildcards()
CELL = Cell.wildcards()
BASELINE_RUN = RunKey.wildcards(method="{baseline}")


def split_entry(dataset, split):
    """A dataset's config entry as one split reads it: without the free-text description
    and without the other splits, so editing the description or adding or changing another
    split does not re-cut this split's windows (and so re-run everything drawn from them)."""
    entry = {k: v for k, v in config["datasets"][dataset].items() if k != "description"}
    # Keys sorted at every level: Snakemake compares params as text, and an overlay that
    # merges into the entry reorders its keys without changing it.
    return json.loads(json.dumps({**entry, "splits": {split: entry["splits"][split]}}, sort_keys=True))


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
    baseline=_alternatives(STUDY.baselines),
    seed=r"\d+",


def check_window_files():
    """Refuse to start when a window file of the study exists but is damaged (every array's CRC,
    medirl.data.windows.window_file_problem) or holds another split's or cell's windows (its stored
    identity): the jobs that read it would delete their good outputs and then fail, or score the
    wrong windows under this file's name.

    The advice rebuilds exactly the damaged files and, for a split's windows, the draws cut from
    them: rebuilt byte for byte, a draw Snakemake can checksum (up to 1 MB) leaves the jobs that
    read it done, where a draw left older than its rebuilt windows would rerun its whole cell."""
    paths = {SplitKey(d, s).windows_npz(): SplitKey(d, s) for d, s in STUDY.splits}
    paths |= {cell.draw_npz(): cell for cell in STUDY.cells()}
    present = [p for p in paths if os.path.isfile(p)]
    # Threads: zlib decompresses without the GIL (the default study's windows: 3 s in one thread).
    with ThreadPoolExecutor() as pool:
        problems = pool.map(lambda p: window_file_problem(p, file_identity(paths[p])), present)
    damaged = [(p, problem) for p, problem in zip(present, problems) if problem]
    if damaged:
        listed = "\n".join(f"  {p}: {problem}" for p, problem in damaged)
        splits = {paths[p] for p, _ in damaged if isinstance(paths[p], SplitKey)}
        rebuild = [p for p, _ in damaged]
        rebuild += [c.draw_npz() for c in STUDY.cells() if SplitKey(c.dataset, c.split) in splits
                    and os.path.isfile(c.draw_npz()) and c.draw_npz() not in rebuild]
        advice = rebuild_advice(*rebuild)
        raise ValueError(f"damaged or misplaced window files (nothing was run):\n{listed}\n"
                         f"{advice[0].upper()}{advice[1:]}.")


def check_dataset_entries():
    """Refuse to start when a dataset entry of the study does not fit the files already fetched
    (medirl.data.preflight: the first lines of each file parse with its format; a sha256 that neither
    the file under data_dir nor the mirror's copy has): the first data job would fail after Snakemake
    deleted its output, and reverting the entry would then rerun everything downstream of it."""
    try:
        mirror = resolve_mirror(config.get("data_mirror"))
    except DataFetchError:
        mirror = None  # a mirror that is not a folder is fetch_data's error, naming where it came from
    problems = []
    for name in STUDY.dataset_names:
        splits = [s for d, s in STUDY.splits if d == name]
        verified = verified_checksums(DatasetKey(name).checksums())
        problems += entry_problems(STUDY.datasets[name], splits, config["data_dir"], mirror, verified)
    if problems:
        listed = "\n".join(f"  {p}" for p in problems)
        raise ValueError(f"dataset entries that do not fit the fetched files (nothing was run):\n{listed}")


# Once, in the process that plans the jobs (not again in each job's own Snakemake on a cluster node).
if workflow.is_main_process:
    check_dataset_entries()
    check_window_files()


onstart:
    # Jobs that run on this machine need the configured device here: `device: cuda` without a GPU
    # stops the run before its first job (on a cluster the nodes' devices are the jobs' to check).
    # torch is imported only then, not when every DAG is built.
    if workflow.local_exec and str(config["device"]).startswith("cuda"):
        from medirl.runtime import select_device

        select_device(config["device"], where="device")


def subset_sizes(wildcards):
    """The ``{subset}``'s sizes (config ``subsets``), a job's ``params.subset``."""
    return STUDY.subsets[wildcards.subset]


def eval_tables():
    """Per-window error tables of every method run in the study (models and baselines):
    the files a job script reads (the models' are inside their jobs' folders, eval_inputs)."""
    return [run.eval_csv() for run in STUDY.runs()]


def eval_inputs():
    """What the eval tables come from, as inputs of the jobs that read them (each baseline file, each model job's folder)."""
    return [run.eval_csv() for run in STUDY.baseline_runs()] + [job.eval_dir() for job in STUDY.model_jobs()]


def loss_tables():
    """Training histories of every model run (inside the model jobs' train folders)."""
    return [run.losses_csv() for run in STUDY.model_runs()]


def train_inputs():
    """Every model job's train folder, as a rule input (the runs' losses and records are inside)."""
    return [job.train_dir() for job in STUDY.model_jobs()]


def upstream_benchmarks():
    """Benchmark TSVs of every job the report summarises (run times in its provenance)."""
    out = expand(rules.fetch_data.benchmark, dataset=sorted(STUDY.dataset_names))
    out += [rules.prepare_windows.benchmark.format(dataset=d, split=s) for d, s in STUDY.splits]
    out += [cell.benchmark("draw") for cell in STUDY.cells()]
    out += [run.benchmark("baseline") for run in STUDY.baseline_runs()]
    out += [job.benchmark("model") for job in STUDY.model_jobs()]
    return out + [rules.aggregate.benchmark]


def scene_figure_run():
    """The kept run the scene figures draw, or None: the configured variant on the configured
    split, in the first subset (config order) and lowest seed that keep its checkpoint."""
    report_cfg = config["report"]
    split = report_cfg.get("scene_figure_split")
    variant = report_cfg.get("scene_figure_variant") or STUDY.reference
    order = list(STUDY.subsets)
    runs = [r for r in STUDY.kept_runs() if r.split == split and r.method == variant]
    return min(runs, key=lambda r: (order.index(r.subset), r.seed, r.dataset), default=None)


SCENE_RUN = scene_figure_run()


def scene_figures():
    """The scene figures' PNGs (rule report embeds them); none without a kept run to draw."""
    return list(rules.scene_figures.output) if SCENE_RUN is not None else []
