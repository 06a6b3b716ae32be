"""A hard-killed study resumes to the same numbers (docs/operations.md, "Interrupted runs").

The quick study's ETH/UCY cell (``tests/quick_slim.yaml``: twelve model jobs) is started in
a fresh working copy and SIGKILLed, with all its job processes, once a few model jobs
have finished; the test checks that the kill
really fell mid-run (no ``metrics.csv`` yet, Snakemake's lock left behind, the next
run refused), then follows docs/operations.md: ``--unlock``, the same command again. The
resumed run must redo only part of the jobs and write ``metrics.csv`` rows identical
to the clean run's of the same keys, every row of that cell (the ``quick_study``
fixture, shared with test_workflow.py).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import QUICK_SLIM, QUICK_TIMEOUT_S, copy_workflow, reference_rows, snakemake

METRICS = Path("results/tables/metrics.csv")
#: Benchmark folders of the jobs that come before any model is trained.
UPSTREAM_RULES = {"fetch_data", "prepare_windows", "draw", "baseline"}
#: Model jobs finished before the kill (the study has twelve; two run at a time).
KILL_AFTER_MODEL_JOBS = 3


def finished_model_jobs(workdir: Path) -> int:
    """Model jobs (rule model) Snakemake has finished: each writes its benchmark file last."""
    bench = workdir / "benchmarks"
    if not bench.is_dir():
        return 0
    return sum(1 for p in bench.rglob("*.tsv") if p.relative_to(bench).parts[0] not in UPSTREAM_RULES
               and len(p.relative_to(bench).parts) > 1)


def planned_jobs(output: str) -> int:
    """The job total of the first 'Job stats' table Snakemake printed."""
    match = re.search(r"^total\s+(\d+)\s*$", output, flags=re.MULTILINE)
    assert match, output[-3000:]
    return int(match.group(1))


def kill_mid_run(workdir: Path, env: dict) -> None:
    """Start the quick study in its own process group and SIGKILL the whole group once
    ``KILL_AFTER_MODEL_JOBS`` model jobs have finished."""
    with open(workdir / "killed_run.log", "w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "snakemake", "--cores", "2", *QUICK_SLIM], cwd=workdir, env=env,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + QUICK_TIMEOUT_S
        try:
            while finished_model_jobs(workdir) < KILL_AFTER_MODEL_JOBS:
                assert proc.poll() is None, "the study ended before it could be killed:\n" + (
                    (workdir / "killed_run.log").read_text()[-3000:])
                assert time.monotonic() < deadline, "no model job finished in time"
                time.sleep(0.2)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # snakemake and every job it started
            proc.wait()
    for _ in range(100):  # the jobs die with it; wait until none is left writing
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    pytest.fail("processes of the killed study survived SIGKILL")


@pytest.mark.e2e
def test_killed_quick_study_unlocks_resumes_and_matches_a_clean_run(quick_study, study_env, tmp_path):
    workdir = copy_workflow(tmp_path / "killed")
    t0 = time.monotonic()
    kill_mid_run(workdir, study_env)
    killed_at = time.monotonic() - t0

    # The kill fell mid-run: no table yet, the lock left behind, and the next run refused.
    assert not (workdir / METRICS).exists()
    assert list((workdir / ".snakemake" / "locks").iterdir())
    refused = snakemake(workdir, "--cores", "2", *QUICK_SLIM, env=study_env, timeout=300)
    assert refused.returncode != 0
    # Snakemake checks for incomplete outputs before the lock: a job cut off after
    # writing all its outputs (but before Snakemake recorded it) is reported first.
    said = refused.stdout + refused.stderr
    assert "Directory cannot be locked" in said or "seem to be incomplete" in said, said[-3000:]

    # docs/operations.md's recipe: unlock with the same config, then the same command.
    unlocked = snakemake(workdir, "--unlock", *QUICK_SLIM, env=study_env, timeout=300)
    assert unlocked.returncode == 0, unlocked.stderr[-3000:]
    t1 = time.monotonic()
    rerun = snakemake(workdir, "--cores", "2", *QUICK_SLIM, env=study_env, timeout=QUICK_TIMEOUT_S)
    fallback = rerun.returncode != 0 and "seem to be incomplete" in rerun.stderr
    if fallback:  # a job cut off after writing all its outputs: docs/operations.md's --rerun-incomplete
        rerun = snakemake(workdir, "--cores", "2", *QUICK_SLIM, "--rerun-incomplete", env=study_env,
                          timeout=QUICK_TIMEOUT_S)
    assert rerun.returncode == 0, rerun.stderr[-6000:]

    # It resumed (the finished jobs were kept) and gives the clean run's numbers exactly.
    planned, resumed_jobs = planned_jobs((workdir / "killed_run.log").read_text()), planned_jobs(rerun.stderr)
    print(f"resume: killed after {killed_at:.0f} s, rerun of {resumed_jobs}/{planned} jobs in "
          f"{time.monotonic() - t1:.0f} s{' (with --rerun-incomplete)' if fallback else ''}; "
          f"clean quick study {quick_study.wall_s:.0f} s")
    assert 0 < resumed_jobs <= planned - KILL_AFTER_MODEL_JOBS, (resumed_jobs, planned)
    # Every row of its cell (reference_rows: no method lost), equal to the clean run's.
    resumed = pd.read_csv(workdir / METRICS)
    pd.testing.assert_frame_equal(resumed, reference_rows(resumed, pd.read_csv(quick_study.workdir / METRICS)),
                                  check_exact=True)
    assert len(resumed) >= 8, len(resumed)
