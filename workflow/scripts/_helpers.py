"""Support for the workflow's job scripts (not method logic: that is in ``medirl``).

* :func:`mock_snakemake` lets every script run outside Snakemake for debugging,
  with the same inputs, outputs, params, log and config that the rule would give
  it::

      .venv/bin/python workflow/scripts/model.py           # uses the defaults in the script
      # or, in a Python session at the repository root:
      snakemake = mock_snakemake("model", dataset="thor_magni", split="scenario5",
                                 subset="seed_scale", variant="original", seed="0")

* :func:`job_logging` sends a job's output (progress lines, warnings, a
  traceback) into the rule's ``log:`` file.
* :func:`job_device` sets up torch for a job (device, threads, seed).
"""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

#: The repository root: workflow/scripts/ is two levels below it.
REPO_ROOT = Path(__file__).resolve().parents[2]


def mock_snakemake(rulename: str, configfiles: tuple[str, ...] = (), workdir: str | os.PathLike | None = None,
                   **wildcards: str):
    """Build the ``snakemake`` object a job of ``rulename`` would get, without running Snakemake.

    Parses the workflow (the root ``Snakefile``, its config files and
    ``configfiles`` overlaid in order, as ``--configfile`` would), instantiates the
    job of ``rulename`` for ``wildcards`` exactly as the DAG would, and returns a
    :class:`snakemake.script.Snakemake` with absolute input/output/log paths.
    Changes the working directory to ``workdir`` (as ``snakemake --directory``;
    default: the repository root, where Snakemake runs). Raises ``ValueError``
    for an unknown rule or missing/extra wildcards.
    """
    from snakemake.api import SnakemakeApi
    from snakemake.dag import DAG
    from snakemake.iocontainers import Namedlist
    from snakemake.jobs import Job
    from snakemake.script import Snakemake
    from snakemake.settings.types import ConfigSettings, OutputSettings, ResourceSettings

    workdir = Path(workdir or REPO_ROOT).resolve()
    configfiles = [Path(f).absolute() for f in configfiles]
    os.chdir(workdir)
    with SnakemakeApi(OutputSettings(quiet={"all"})) as api:
        workflow_api = api.workflow(
            resource_settings=ResourceSettings(cores=1),
            config_settings=ConfigSettings(configfiles=configfiles),
            snakefile=REPO_ROOT / "Snakefile",
            workdir=workdir,
        )
        workflow_api.dag()  # sets the workflow's (default) DAG settings that a Job needs
        workflow = workflow_api._workflow
        rules = {rule.name: rule for rule in workflow.rules}
        if rulename not in rules:
            raise ValueError(f"mock_snakemake: no rule {rulename!r}; rules: {sorted(rules)}")
        rule = rules[rulename]
        expected = set(rule.wildcard_names)
        if set(wildcards) != expected:
            raise ValueError(
                f"mock_snakemake: rule {rulename} takes wildcards {sorted(expected)}, got {sorted(wildcards)}"
            )
        dag = DAG(workflow, rules=[rule])
        job = Job(rule, dag, {k: str(v) for k, v in wildcards.items()})
        # Clones keep the item names (snakemake.input.windows ...) with absolute paths,
        # so the script works whatever directory it is later run from.
        input_, output, log = (
            Namedlist(toclone=files, custom_map=lambda f: os.path.abspath(str(f)))
            for files in (job.input, job.output, job.log)
        )
        job_obj = Snakemake(
            input_,
            output,
            job.params,
            job.wildcards,
            job.threads,
            job.resources,
            log,
            workflow.config,
            rule.name,
            None,
        )
    os.chdir(workdir)  # leaving the API context restores the directory it started in
    for path in [*job_obj.output, *job_obj.log]:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    return job_obj


@contextlib.contextmanager
def job_logging(snakemake):
    """Within the block, stdout, stderr and ``logging`` go to the rule's first log file.

    An exception raised in the block is written there with its traceback before
    it propagates, so ``snakemake --show-failed-logs`` shows why a job failed.
    """
    log_path = Path(snakemake.log[0])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w", buffering=1) as fh:
        handler = logging.StreamHandler(fh)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root = logging.getLogger()
        root.addHandler(handler)
        root.setLevel(logging.INFO)
        try:
            with contextlib.redirect_stdout(fh), contextlib.redirect_stderr(fh):
                try:
                    yield
                except BaseException:
                    logging.getLogger(snakemake.rule).exception("job failed")
                    raise
        finally:
            root.removeHandler(handler)


def job_device(snakemake, seed: int | None = None):
    """Set up torch for this job: the config's ``device``, the rule's threads, and
    ``seed`` (default: the ``{seed}`` wildcard; a model job, which runs several seeds,
    seeds each run again with :func:`medirl.runtime.seed_everything`).

    Returns the torch device.
    """
    from medirl.runtime import RuntimeConfig

    runtime = RuntimeConfig.from_dict({"device": snakemake.config["device"]}, where="config")
    return runtime.setup(threads=snakemake.threads, seed=int(snakemake.wildcards.seed) if seed is None else seed)
