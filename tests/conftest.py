"""Shared fixtures: the repository, the data mirror, and one real run of the quick study.

``quick_study`` runs ``snakemake --cores 2 --configfile config/quick.yaml`` once per
test session in a temporary copy of the workflow, so every test that needs a
finished study (tables, report, rerun behaviour) shares that one run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest
import yaml
from snakemake.utils import update_config
from medirl.aggregate import BLOCK, KEYS
from medirl.study import drop_removed_entries

REPO = Path(__file__).resolve().parents[1]

#: What a run of the workflow needs from the repository; the medirl package
#: itself comes from the installed (editable) environment.
WORKFLOW_ENTRIES = ("Snakefile", "config", "workflow", "envs", "report")

#: Limit for one real quick-study run (measured: about 3.5 min on a loaded 2-core machine).
QUICK_TIMEOUT_S = 900


#: Every shipped study: the overlays of config/ as the README runs them (over config.yaml).
SHIPPED_OVERLAYS = [(), ("config/quick.yaml",), ("config/full.yaml",), ("config/benchmark.yaml",),
                    ("config/benchmark.yaml", "config/benchmark_table_only.yaml"),
                    ("config/tune.yaml",),
                    ("config/quick.yaml", str(REPO / "tests/quick_slim.yaml"))]

#: The quick study's one ETH/UCY cell (tests/quick_slim.yaml over config/quick.yaml): the
#: study the SLURM and resume tests run a second time, to compare with ``quick_study``.
QUICK_SLIM = ("--configfile", "config/quick.yaml", str(REPO / "tests/quick_slim.yaml"))


def load_config(*overlays: str) -> dict:
    """The config Snakemake builds: datasets.yaml, config.yaml, then each overlay,
    deep-merged by Snakemake's own ``update_config``; null entries of the removable sections dropped
    (the overlay convention documented in config/quick.yaml)."""
    config: dict = {}
    for name in ("config/datasets.yaml", "config/config.yaml", *overlays):
        update_config(config, yaml.safe_load((REPO / name).read_text()))
    return drop_removed_entries(config)


def without_the_choice(config: dict) -> dict:
    """``config`` with ``extended`` choosing no other network (``deterministic_from: []``): its entry
    ``extended_no_choice``, now the same as ``extended``, removed and the entries extending it extending
    ``extended``. Changes ``config`` in place and returns it."""
    ablations = config["ablations"]
    ablations["extended"]["deterministic_from"] = []
    del ablations["extended_no_choice"]
    for entry in ablations.values():
        if isinstance(entry, dict) and entry.get("extends") == "extended_no_choice":
            entry["extends"] = "extended"
    return config


def copy_workflow(dest: Path) -> Path:
    """A fresh working copy of the workflow in ``dest`` (outputs then land there)."""
    dest.mkdir(parents=True, exist_ok=True)
    for entry in WORKFLOW_ENTRIES:
        src = REPO / entry
        if src.is_dir():
            shutil.copytree(src, dest / entry, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.is_file():
            shutil.copy2(src, dest / entry)
    return dest


def reference_rows(table: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    """The rows of the ``metrics.csv`` table ``reference`` with the keys (:data:`medirl.aggregate.KEYS`)
    of ``table``'s rows, in ``table``'s order: a study whose jobs are a subset of another's,
    compared with it row for row. Fails if ``table`` has no row, a repeated key or a key
    ``reference`` lacks, or lacks a row ``reference`` has in one of ``table``'s blocks
    (:data:`medirl.aggregate.BLOCK`: a method lost)."""
    keys, block = list(KEYS), list(BLOCK)
    assert len(table) > 0, "no rows to compare"
    assert not table.duplicated(keys).any(), f"repeated keys {keys}"
    merged = table[keys].merge(reference, on=keys, how="left", indicator=True, validate="one_to_one")
    missing = merged[merged["_merge"] != "both"]
    assert missing.empty, f"keys not in the reference:\n{missing[keys]}"
    in_blocks = reference.merge(table[block].drop_duplicates(), on=block)
    assert len(in_blocks) == len(table), f"{len(table)} rows, the reference has {len(in_blocks)} in their blocks"
    return merged.drop(columns="_merge")[list(table.columns)]


def snakemake(workdir: Path, *args: str, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run this environment's Snakemake in ``workdir``; output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=workdir,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


#: The local data mirror: ``$MEDIRL_DATA_MIRROR`` (relative to the repository root, as in the
#: README's test command), else ``../shared/data`` beside the repository.
MIRROR = ((REPO / os.environ["MEDIRL_DATA_MIRROR"]) if os.environ.get("MEDIRL_DATA_MIRROR")
          else REPO.parent / "shared" / "data").resolve()

#: Set to 1 to skip, instead of fail, the tests that need the data mirror.
SKIP_DATA_TESTS = "MEDIRL_SKIP_DATA_TESTS"


def require_data(*parts: str) -> Path:
    """The mirror's folder ``parts``; a test that needs it fails when it is missing (skips with
    ``MEDIRL_SKIP_DATA_TESTS=1``), saying what to set."""
    path = MIRROR.joinpath(*parts)
    if not path.exists():
        message = (f"no data at {path}: set MEDIRL_DATA_MIRROR to a folder of the published data files "
                   f"(README, 'Tests and the data they need'), or {SKIP_DATA_TESTS}=1 to skip the tests that need them")
        if os.environ.get(SKIP_DATA_TESTS) == "1":
            pytest.skip(message)
        pytest.fail(message, pytrace=False)
    return path


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    """A test marked ``@pytest.mark.data("folder", ...)`` needs those folders of the mirror."""
    for marker in item.iter_markers("data"):
        for folder in marker.args:
            require_data(folder)


@pytest.fixture(scope="session")
def data_mirror() -> Path:
    """The local data mirror (:data:`MIRROR`), which the test needs."""
    return require_data()


@pytest.fixture(scope="session")
def study_env(data_mirror: Path) -> dict:
    """Environment for workflow runs: the mirror as an absolute path (runs happen in temp folders)."""
    return {**os.environ, "MEDIRL_DATA_MIRROR": str(data_mirror)}


@dataclass(frozen=True)
class StudyRun:
    """A finished workflow run."""

    workdir: Path
    """Working copy the run wrote into (results/, logs/, benchmarks/ ...)."""
    wall_s: float
    """Wall-clock seconds of the run."""
    stdout: str
    """Snakemake's output (its log goes to stderr)."""
    stderr: str


@pytest.fixture(scope="session")
def quick_study(tmp_path_factory, study_env) -> StudyRun:
    """One real run of the quick study (config/quick.yaml), shared by the session."""
    workdir = copy_workflow(tmp_path_factory.mktemp("quick_study"))
    t0 = time.monotonic()
    done = snakemake(workdir, "--cores", "2", "--configfile", "config/quick.yaml", env=study_env,
                     timeout=QUICK_TIMEOUT_S)
    wall = time.monotonic() - t0
    assert done.returncode == 0, f"quick study failed (rc {done.returncode}):\n{done.stderr[-6000:]}"
    print(f"quick study: {wall:.0f} s wall in {workdir}")
    return StudyRun(workdir=workdir, wall_s=wall, stdout=done.stdout, stderr=done.stderr)
