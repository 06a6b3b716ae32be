"""One lock of exact versions (envs/requirements.lock) serves every install route."""

from __future__ import annotations

import importlib.metadata
import json
import os
import re
import subprocess
import sys
import zipfile

import yaml

from conftest import REPO

sys.path.insert(0, str(REPO / "envs"))
from sync_env import LOCK, conda_env, locked  # noqa: E402


def canonical(name: str) -> str:
    """A distribution's canonical name (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def pins() -> dict[str, str]:
    """Lock: canonical package name -> exact version."""
    out = {}
    for line in locked(LOCK.read_text()):
        name, sep, version = line.partition("==")
        assert sep and re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name) and version, f"not an exact pin: {line!r}"
        out[canonical(name)] = version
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
    installed = {canonical(d.metadata["Name"]): d.version for d in importlib.metadata.distributions()}
    wrong = {name: (version, installed.get(name)) for name, version in pins().items()
             if installed.get(name, "").split("+")[0] != version}
    assert not wrong, f"installed versions differ from envs/requirements.lock (locked, installed): {wrong}"


def test_pip_installs_from_the_lock_only_what_the_lock_pins(tmp_path):
    """pip's own resolution of the lock (``pip install --dry-run -r envs/requirements.lock``) into an empty
    environment installs exactly the locked versions, so no dependency (setuptools, which torch requires) is left
    to whatever version is newest the day it is installed. Offline: pip resolves against a local index of this
    environment's distributions (the locked versions, by the test above), each a wheel holding only its metadata."""
    for dist in importlib.metadata.distributions():
        name, version = dist.metadata["Name"], dist.version
        if canonical(name) == "medirl":
            continue
        info = f"{re.sub(r'[-_.]+', '_', name)}-{version}.dist-info"
        with zipfile.ZipFile(tmp_path / f"{re.sub(r'[-_.]+', '_', name)}-{version}-py3-none-any.whl", "w") as wheel:
            wheel.writestr(f"{info}/METADATA", dist.read_text("METADATA"))
            wheel.writestr(f"{info}/WHEEL", "Wheel-Version: 1.0\nRoot-Is-Purelib: true\nTag: py3-none-any\n")
            wheel.writestr(f"{info}/RECORD", "")
    # This machine's pip settings (indexes, find-links, constraints) left out: only the local index counts.
    environment = {key: value for key, value in os.environ.items() if not key.startswith("PIP_")}
    environment["PIP_CONFIG_FILE"] = os.devnull
    resolved = subprocess.run([sys.executable, "-m", "pip", "install", "--dry-run", "--ignore-installed", "--quiet",
                               "--no-index", "--find-links", str(tmp_path), "--report", "-", "-r", str(LOCK)],
                              capture_output=True, text=True, env=environment, check=False)
    assert resolved.returncode == 0, f"pip cannot resolve the lock from the locked versions:\n{resolved.stderr}"
    installs = {canonical(p["metadata"]["name"]): p["metadata"]["version"].split("+")[0]
                for p in json.loads(resolved.stdout)["install"]}
    assert installs == pins(), (f"pip installs beyond the lock {sorted(installs.items() - pins().items())}, "
                                f"the lock pins what pip does not install {sorted(pins().items() - installs.items())}")
