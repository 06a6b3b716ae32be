"""Where a study's files live: the path layout of datasets, splits, cells, runs and model jobs (no torch, no config).

:class:`DatasetKey` (one dataset: its verified checksums), :class:`SplitKey` (one
dataset split: its cut windows), :class:`Cell` (one dataset split x subset x seed:
every method in it sees the same windows), :class:`RunKey` (one method in one cell:
its train folder's files, its errors) and :class:`ModelJob` (one variant on every
seed of one subset) format their paths below the roots ``resources/...``,
``results/train``, ``results/eval``, ``logs/{rule}`` and ``benchmarks/{rule}``, also
as Snakemake wildcard patterns, and parse them back; the file names of a run's train
folder are spelled here once (:data:`MODEL_JSON`, :data:`MODEL_PT`,
:data:`LOSSES_CSV`). :mod:`medirl.study` builds the grid of them from a config (and
re-exports them).
"""

from __future__ import annotations

import os
import re
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

__all__ = ["RUN_PATH", "CELL_PATH", "MODEL_JOB_PATH", "RUN_FIELDS", "MODEL_JSON", "MODEL_PT", "LOSSES_CSV",
           "WINDOWS_ROOT", "DatasetKey", "SplitKey", "Cell", "RunKey", "ModelJob"]

RUN_PATH = "{dataset}/{split}/{subset}/{method}/seed{seed}"
"""Layout of one run's results below a root (``results/eval``, ``logs/train``, ...)."""
CELL_PATH = "{dataset}/{split}/{subset}/seed{seed}"
"""Layout of a job that serves every method of one cell (rule ``baseline``)."""
MODEL_JOB_PATH = "{dataset}/{split}/{subset}/{variant}"
"""Layout of a model job (rule ``model``): one variant on every seed of one (dataset, split, subset)."""
SPLIT_PATH = "{dataset}/{split}"
"""Layout of a split's cut windows and of its job (rule ``prepare_windows``)."""
DATASET_PATH = "{dataset}"
"""Layout of a dataset's checksums and of its job (rule ``fetch_data``)."""

TRAIN_ROOT = "results/train"
"""Root of the trained runs (:meth:`RunKey.train_dir`, :meth:`ModelJob.train_dir`)."""
EVAL_ROOT = "results/eval"
"""Root of the per-window error files (:meth:`RunKey.eval_csv`, :meth:`ModelJob.eval_dir`)."""
DRAW_ROOT = "resources/draws"
"""Root of the cells' windows (:meth:`Cell.draw_npz`)."""
WINDOWS_ROOT = "resources/windows"
"""Root of the splits' cut windows (:meth:`SplitKey.windows_npz`; the data layer's ``cache_dir``)."""
CHECKSUMS_ROOT = "resources/checksums"
"""Root of the datasets' verified checksums (:meth:`DatasetKey.checksums`)."""

MODEL_JSON = "model.json"
"""A run's record (:class:`medirl.record.RunRecord`), in its train folder."""
MODEL_PT = "model.pt"
"""A kept run's state dict (config ``keep_models``), in its train folder."""
LOSSES_CSV = "losses.csv"
"""A run's per-epoch losses (:data:`medirl.record.LOSS_COLUMNS`), in its train folder."""

_SEED = re.compile(r"seed(\d+)")


class _Layout:
    """Path formatting shared by the keys below (a frozen dataclass each)."""

    TEMPLATE: str = ""

    def path(self) -> str:
        """The key's path below a root (:attr:`TEMPLATE`)."""
        return self.TEMPLATE.format(**asdict(self))

    def under(self, root: str, suffix: str = "") -> str:
        """``<root>/<path><suffix>``: every file or folder of the key."""
        return f"{root}/{self.path()}{suffix}"

    def log(self, rule: str) -> str:
        """``logs/{rule}/<path>.log``."""
        return self.under(f"logs/{rule}", ".log")

    def benchmark(self, rule: str) -> str:
        """``benchmarks/{rule}/<path>.tsv``."""
        return self.under(f"benchmarks/{rule}", ".tsv")

    @classmethod
    def wildcards(cls, **fixed: str):
        """The key whose fields are Snakemake wildcards ``"{name}"`` except the ``fixed`` ones:
        its paths are the rules' patterns (``RunKey.wildcards(method="{variant}").eval_csv()``
        is ``results/eval/{dataset}/{split}/{subset}/{variant}/seed{seed}.csv``)."""
        return cls(**({f.name: "{" + f.name + "}" for f in fields(cls)} | fixed))


@dataclass(frozen=True, order=True)
class DatasetKey(_Layout):
    """One dataset: its verified checksums (rule ``fetch_data``), its log and benchmark."""

    TEMPLATE = DATASET_PATH

    dataset: str

    def checksums(self) -> str:
        """The dataset's verified files, ``<sha256>  <path>`` per line (``sha256sum -c`` format)."""
        return self.under(CHECKSUMS_ROOT, ".sha256")


@dataclass(frozen=True, order=True)
class SplitKey(_Layout):
    """One split of a dataset: its cut windows (rule ``prepare_windows``), its log and benchmark."""

    TEMPLATE = SPLIT_PATH

    dataset: str
    split: str

    def windows_npz(self, root: str | os.PathLike = WINDOWS_ROOT) -> str:
        """The split's train/val/test windows (``SplitData`` npz) below ``root`` (the data layer's cache folder)."""
        return self.under(os.fspath(root), ".npz")


@dataclass(frozen=True, order=True)
class Cell(_Layout):
    """One (dataset, split, subset, seed) of the grid: every method in it sees the same windows.

    Its path (:data:`CELL_PATH`) names the jobs that serve a whole cell (rule ``baseline``).
    """

    TEMPLATE = CELL_PATH

    dataset: str
    split: str
    subset: str
    seed: int

    def run(self, method: str) -> "RunKey":
        """The run of ``method`` in this cell."""
        return RunKey(self.dataset, self.split, self.subset, method, self.seed)

    def draw_npz(self) -> str:
        """The cell's windows (its subset's draw for its seed, ``SplitData`` npz): every method reads them."""
        return self.under(DRAW_ROOT, ".npz")


@dataclass(frozen=True, order=True)
class RunKey(_Layout):
    """One run: (dataset, split, subset, method, seed); formats and parses its result paths.

    ``method`` is a variant name (trained model) or a baseline name. Formatting:
    :meth:`path`, :meth:`train_dir` (and its files :meth:`model_json`, :meth:`model_pt`,
    :meth:`losses_csv`), :meth:`eval_csv`, :meth:`log`, :meth:`benchmark`;
    the Snakemake patterns are the same methods on :meth:`wildcards`. Parsing
    (root-agnostic: only the trailing components are read): :meth:`from_eval_csv`, :meth:`from_run_file`,
    :meth:`from_train_file`.
    """

    TEMPLATE = RUN_PATH

    dataset: str
    split: str
    subset: str
    method: str
    seed: int

    def as_dict(self) -> dict[str, Any]:
        """``{dataset, split, subset, method, seed}``."""
        return asdict(self)

    def cell(self) -> "Cell":
        """The cell the run is scored in."""
        return Cell(self.dataset, self.split, self.subset, self.seed)

    def job(self) -> "ModelJob":
        """The model job that trains this run (``method`` is a variant)."""
        return ModelJob(self.dataset, self.split, self.subset, self.method)

    def train_dir(self) -> str:
        """Folder of a trained model: :meth:`model_json`, :meth:`losses_csv` and, where kept, :meth:`model_pt`."""
        return self.under(TRAIN_ROOT)

    def model_json(self) -> str:
        """The run's record (:data:`MODEL_JSON`)."""
        return f"{self.train_dir()}/{MODEL_JSON}"

    def model_pt(self) -> str:
        """The run's state dict (:data:`MODEL_PT`), written where config ``keep_models`` keeps it."""
        return f"{self.train_dir()}/{MODEL_PT}"

    def losses_csv(self) -> str:
        """The run's per-epoch losses (:data:`LOSSES_CSV`)."""
        return f"{self.train_dir()}/{LOSSES_CSV}"

    def eval_csv(self) -> str:
        """Per-window error file of the run (models and baselines alike)."""
        return self.under(EVAL_ROOT, ".csv")

    @classmethod
    def from_eval_csv(cls, path: str | os.PathLike) -> "RunKey":
        """Parse ``.../{dataset}/{split}/{subset}/{method}/seed{seed}.csv``."""
        return cls.from_run_file(path, ".csv", "an eval file")

    @classmethod
    def from_run_file(cls, path: str | os.PathLike, suffix: str, what: str = "a run file") -> "RunKey":
        """Parse ``.../{dataset}/{split}/{subset}/{method}/seed{seed}<suffix>`` (an eval
        ``.csv``, a ``logs/`` ``.log``, a ``benchmarks/`` ``.tsv``)."""
        p = Path(path)
        match = _SEED.fullmatch(p.stem)
        if len(p.parts) < 5 or p.suffix != suffix or match is None:
            raise ValueError(f"{path}: not {what} path "
                             f"'.../{{dataset}}/{{split}}/{{subset}}/{{method}}/seed{{N}}{suffix}'")
        return cls(*p.parts[-5:-1], seed=int(match.group(1)))

    @classmethod
    def from_train_file(cls, path: str | os.PathLike, name: str | None = None) -> "RunKey":
        """Parse ``.../{dataset}/{split}/{subset}/{method}/seed{seed}/<file>`` (``name``: the file name required)."""
        p = Path(path)
        match = _SEED.fullmatch(p.parent.name)
        if len(p.parts) < 6 or match is None or (name is not None and p.name != name):
            raise ValueError(f"{path}: not a '.../{{dataset}}/{{split}}/{{subset}}/{{method}}/seed{{N}}/"
                             f"{name or '<file>'}' path")
        return cls(*p.parts[-6:-2], seed=int(match.group(1)))


@dataclass(frozen=True, order=True)
class ModelJob(_Layout):
    """One model job (rule ``model``): a variant trained and scored on every seed of one
    (dataset, split, subset), one after the other in one process.

    One process per job rather than per run, so that torch's import (about 1.5 s here)
    and the rest of a process's start-up are paid once per job
    (``python -m medirl.bench overhead``). The job's outputs are two folders, its
    :meth:`eval_dir` and its :meth:`train_dir`, holding exactly the files of its runs
    (:meth:`RunKey.eval_csv`, :meth:`RunKey.train_dir`), so every run's paths are the
    same as a baseline's or as before; its log and benchmark are per job
    (:data:`MODEL_JOB_PATH`).
    """

    TEMPLATE = MODEL_JOB_PATH

    dataset: str
    split: str
    subset: str
    variant: str

    def run(self, seed: int) -> RunKey:
        """The job's run on ``seed``."""
        return RunKey(self.dataset, self.split, self.subset, self.variant, seed)

    def eval_dir(self) -> str:
        """Folder of the job's per-window error files, ``seed{N}.csv`` per run (an output of rule ``model``)."""
        return self.under(EVAL_ROOT)

    def train_dir(self) -> str:
        """Folder of the job's trained runs, ``seed{N}/`` per run (an output of rule ``model``)."""
        return self.under(TRAIN_ROOT)

    @classmethod
    def from_benchmark(cls, path: str | os.PathLike) -> "ModelJob":
        """Parse ``.../{dataset}/{split}/{subset}/{variant}.tsv`` (a model job's benchmark)."""
        p = Path(path)
        if len(p.parts) < 4 or p.suffix != ".tsv" or _SEED.fullmatch(p.stem):
            raise ValueError(f"{path}: not a model job benchmark path '.../{{dataset}}/{{split}}/{{subset}}/{{variant}}.tsv'")
        return cls(*p.parts[-4:-1], variant=p.stem)


#: Field names of a run, in path order (the key columns of ``metrics.csv``).
RUN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RunKey))
