"""The quick study through a real single-node SLURM cluster gives the local run's numbers.

A session fixture starts munged, slurmctld and slurmd by hand (no systemd in CI)
with a config written to a temp folder (tests/slurm/slurm_cluster.py), and stops
them by process id when the session ends, whether the tests passed or not. The
quick study then runs from a clean copy of the workflow through
``snakemake-executor-plugin-slurm`` with ``workflow/profiles/slurm``, and is
compared with the session's local ``--cores 2`` run of the same study (the
``quick_study`` fixture of conftest.py, shared with the e2e tests, so only the
SLURM run adds time): every per-window error table and
``results/tables/metrics.csv`` must agree to 1e-9 (same seeds, same threads per
job). Skipped, with the reason, where the SLURM binaries or the plugin are not
installed (``bash .ci/slurm_setup.sh`` installs them; ``.ci/run`` calls it).
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from medirl.aggregate import KEYS

sys.path.insert(0, str(Path(__file__).with_name("slurm")))
from conftest import QUICK_SLIM, REPO, copy_workflow, reference_rows  # noqa: E402
from slurm_cluster import LocalSlurmCluster, missing_binaries, pid_is  # noqa: E402

pytestmark = pytest.mark.slurm

PROFILE = REPO / "workflow" / "profiles" / "slurm"

#: Settings of the test cluster that a real cluster's profile would not have:
#: no accounting (so no account, and job status from squeue, which MinJobAge=3600
#: in tests/slurm/slurm.conf.in makes reliable), a 1 s first status check (the
#: plugin's default 40 s would dominate jobs that take seconds), and logs kept
#: so the test can show which rules ran as SLURM jobs.
TEST_CLUSTER_ARGS = (
    "--slurm-no-account",
    "--slurm-status-command",
    "squeue",
    "--slurm-init-seconds-before-status-checks",
    "1",
    "--slurm-keep-successful-logs",
    "--latency-wait",
    "5",
)

#: Rules whose jobs must have gone through SLURM (fetch_data and report are
#: localrules: they run on the submit host by design).
SUBMITTED_RULES = ("prepare_windows", "draw", "baseline", "model", "aggregate")

#: A job header in Snakemake's output ("rule model:", "localrule model:" inside a job).
_RULE_LINE = re.compile(r"^\s*(?:local)?rule (\w+):", re.MULTILINE)

#: Wall-clock limit of one study run; far above the measured time (docs/slurm.md).
RUN_TIMEOUT_S = 1200


@pytest.fixture(scope="session")
def slurm_cluster():
    """A running single-node cluster for the whole session; daemons stopped by pid at the end."""
    missing = missing_binaries()
    if missing:
        pytest.skip(f"SLURM not installed (missing {', '.join(missing)}); run `bash .ci/slurm_setup.sh`")
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        pytest.skip("snakemake-executor-plugin-slurm not installed; run `bash .ci/slurm_setup.sh`")
    # Not pytest's tmp_path: munged needs every folder above its socket to be
    # searchable by all, and pytest's base folder is private (0700).
    root = Path(tempfile.mkdtemp(prefix="medirl-slurm-"))
    try:
        cluster = LocalSlurmCluster.start(root, timeout=60)  # stops what it started if it fails
        try:
            yield cluster
        finally:
            cluster.stop()
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _snakemake(workdir: Path, args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    with open(log, "w") as out:
        return subprocess.Popen(
            [sys.executable, "-m", "snakemake", *QUICK_SLIM, "--nocolor", *args],
            cwd=workdir,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
        )


def _finish(proc: subprocess.Popen, log: Path, what: str, extra: str = "") -> None:
    """Wait for a study run; on failure or timeout, fail with the end of its log."""
    try:
        rc = proc.wait(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.terminate()  # snakemake cancels its SLURM jobs on SIGTERM
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        rc = None
    if rc != 0:
        tail = "\n".join(log.read_text(errors="replace").splitlines()[-60:])
        status = "timed out" if rc is None else f"exited with {rc}"
        pytest.fail(f"{what} {status}; end of {log}:\n{tail}\n{extra}")


def _eval_tables(workdir: Path) -> dict[str, pd.DataFrame]:
    root = workdir / "results" / "eval"
    return {str(p.relative_to(root)): pd.read_csv(p) for p in sorted(root.rglob("*.csv"))}


def _assert_same_table(a: pd.DataFrame, b: pd.DataFrame, keys: list[str], what: str) -> None:
    a = a.sort_values(keys).reset_index(drop=True)
    b = b.sort_values(keys).reset_index(drop=True)
    try:
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=0, atol=1e-9)
    except AssertionError as err:
        raise AssertionError(f"{what}: SLURM run differs from local run\n{err}") from None


def test_cluster_runs_a_batch_job_with_a_step(slurm_cluster, tmp_path):
    """sbatch a hello-world whose srun step reports the allocation it got."""
    out = tmp_path / "hello.out"
    res = slurm_cluster.run(
        "sbatch",
        "--wait",
        "--cpus-per-task=1",
        "--mem=100",
        f"--output={out}",
        "--wrap",
        'echo "job $SLURM_JOB_ID on $(hostname -s)"; srun --ntasks=1 sh -c \'echo "step cpus=$SLURM_CPUS_PER_TASK"\'',
        timeout=60,
        check=False,
    )
    assert res.returncode == 0, f"{res.stdout}{res.stderr}\n{slurm_cluster.log_tail()}"
    text = out.read_text()
    assert f"on {slurm_cluster.node}" in text, text
    assert "step cpus=1" in text, text
    state = slurm_cluster.run("squeue", "--states=all", "--noheader", "--format=%T", check=False).stdout.split()
    assert "COMPLETED" in state, state


@dataclass(frozen=True)
class SubmittedStudy:
    """A quick-study run through SLURM that has been started (see :func:`slurm_quick_study`)."""

    proc: subprocess.Popen
    """The submitting Snakemake process."""
    workdir: Path
    """Its working copy of the workflow."""
    log: Path
    """Its output."""
    started: float
    """``time.monotonic()`` at start."""


@pytest.fixture(scope="session")
def slurm_quick_study(slurm_cluster, study_env, tmp_path_factory):
    """The quick study submitted through SLURM with workflow/profiles/slurm, started, not awaited.

    Session-scoped so that a test asking for it before ``quick_study`` starts the
    SLURM run first and the local run then overlaps it: the SLURM run spends much
    of its wall time in queue polls and Snakemake start-ups on the node, and
    contention for the cores does not change any number. Killed at the end of
    the session if still running.
    """
    if not (REPO / "Snakefile").exists() or not all((REPO / name).exists() for name in QUICK_SLIM[1:]):
        pytest.skip("the workflow (Snakefile, config/quick.yaml) is not in this tree")
    workdir = copy_workflow(tmp_path_factory.mktemp("slurm_quick_study"))
    log = workdir / "snakemake-slurm.log"
    # Jobs start `python -m snakemake` on the node: this venv must come first there too.
    env = slurm_cluster.env(study_env)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    run = SubmittedStudy(
        proc=_snakemake(workdir, ["--profile", str(PROFILE), *TEST_CLUSTER_ARGS], env, log),
        workdir=workdir,
        log=log,
        started=time.monotonic(),
    )
    yield run
    if run.proc.poll() is None:
        run.proc.kill()
        run.proc.wait()


def test_quick_study_on_slurm_equals_local_run(slurm_cluster, slurm_quick_study, quick_study):
    """The quick study's ETH/UCY cell through SLURM gives the local run's numbers, and really ran in SLURM."""
    slurm_dir = slurm_quick_study.workdir
    _finish(slurm_quick_study.proc, slurm_quick_study.log, "SLURM run", extra=slurm_cluster.log_tail())
    print(
        f"quick study: local {quick_study.wall_s:.0f} s, "
        f"SLURM {time.monotonic() - slurm_quick_study.started:.0f} s (overlapping)"
    )

    # Every rule that should be submitted ran inside a SLURM job (the job logs
    # are those of the Snakemake that the job started on the node), and every
    # job SLURM knows of completed.
    job_logs = list((slurm_dir / ".snakemake" / "slurm_logs").rglob("*.log"))
    rules_in_jobs = {
        m.group(1) for log in job_logs for m in _RULE_LINE.finditer(log.read_text(errors="replace"))
    }
    assert set(SUBMITTED_RULES) <= rules_in_jobs, f"rules seen in SLURM job logs: {sorted(rules_in_jobs)}"
    states = slurm_cluster.run("squeue", "--states=all", "--noheader", "--format=%T", check=False).stdout.split()
    assert states and set(states) == {"COMPLETED"}, f"SLURM job states: {sorted(set(states))}"

    slurm_tables = _eval_tables(slurm_dir)
    assert slurm_tables, "SLURM run wrote no per-window error tables"
    local_eval = quick_study.workdir / "results" / "eval"
    missing = sorted(name for name in slurm_tables if not (local_eval / name).is_file())
    assert not missing, missing
    for name, table in slurm_tables.items():
        _assert_same_table(table, pd.read_csv(local_eval / name), ["window_id"], f"results/eval/{name}")

    # Every row of its cell (reference_rows: no method lost), equal to the local run's.
    slurm_metrics, local_metrics = (pd.read_csv(d / "results" / "tables" / "metrics.csv")
                                    for d in (slurm_dir, quick_study.workdir))
    _assert_same_table(slurm_metrics, reference_rows(slurm_metrics, local_metrics),
                       list(KEYS), "results/tables/metrics.csv")
    assert len(slurm_metrics) >= 8, len(slurm_metrics)


def test_a_second_cluster_starts_beside_the_first_and_stop_kills_it(slurm_cluster):
    """Free ports and a private munge socket let two clusters run at once (two pytest
    sessions on one machine); stop() after a failure leaves none of its daemons."""

    root = Path(tempfile.mkdtemp(prefix="medirl-slurm-"))
    try:
        second = LocalSlurmCluster.start(root, timeout=60)
        pids = dict(second.pids)
        assert set(pids) == {"munged", "slurmctld", "slurmd"}
        assert all(pid_is(pid, daemon) for daemon, pid in pids.items())
        with pytest.raises(RuntimeError, match="simulated"):
            try:
                raise RuntimeError("simulated test failure")
            finally:
                second.stop()
        assert not any(pid_is(pid, daemon) for daemon, pid in pids.items())
    finally:
        shutil.rmtree(root, ignore_errors=True)
    # The session's cluster is untouched.
    assert slurm_cluster.run("sinfo", "--noheader", "--format=%T").stdout.strip() == "idle"
