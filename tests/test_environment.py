"""One lock of exact versions (envs/requirements.lock) serves every install route."""

from __future__ import annotations

import importlib.metadata
import re
import sys

import yaml

from conftest import REPO

sys.path.insert(0, str(REPO / "envs"))
from sync_env import LOCK, conda_env, locked  # noqa: E402


def pins() -> dict[str, str]:
    """Lock: canonical package name -> exact version."""
    out = {}
    for line in locked(LOCK.read_text()):
        name, sep, version = line.partition("==")
        assert sep and re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name) and version, f"not an exact pin: {line!r}"
        out[re.sub(r"[-_.]+", "-", name).lower()] = version
    return out


def test_the_lock_pins_torch_and_snakemake_as_pyproject_does_and_not_the_project():
    locked_pins = pins()
    assert locked_pins["torch"] == "2.13.0" and locked_pins["snakemake"] == "9.27.1"
    assert "medirl" not in locked_pins
    pyproject = (REPO / "pyproject.toml").read_text()
    assert '"torch==2.13.0"' in pyproject and '"snakemake==9.27.1"' in pyproject


def test_the_conda_environment_is_the_lock():
    text = (REPO / "envs/medirl.yaml").read_text()
    assert text == conda_env(LOCK.read_text()), "envs/medirl.yaml is stale: run python envs/sync_env.py"
    pip = next(d["pip"] for d in yaml.safe_load(text)["dependencies"] if isinstance(d, dict))
    assert [p for p in pip if not p.startswith("--")] == locked(LOCK.read_text())


def test_ci_and_the_readme_install_the_lock_then_check():
    ci = (REPO / ".ci/run").read_text()
    readme = (REPO / "README.md").read_text()
    for route in (ci, readme):
        assert "pip install -q -r envs/requirements.lock" in route or "pip install -r envs/requirements.lock" in route
        assert "--no-deps -e ." in route and "pip check" in route
    # No second list of versions beside the lock.
    assert not re.search(r"numpy==|pandas==", ci + readme.split("### The lock")[0])


def test_this_environment_has_exactly_the_locked_versions():
    installed = {re.sub(r"[-_.]+", "-", d.metadata["Name"]).lower(): d.version
                 for d in importlib.metadata.distributions()}
    wrong = {name: (version, installed.get(name)) for name, version in pins().items()
             if installed.get(name, "").split("+")[0] != version}
    assert not wrong, f"installed versions differ from envs/requirements.lock (locked, installed): {wrong}"
