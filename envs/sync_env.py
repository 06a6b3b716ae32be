"""Write envs/medirl.yaml (the rules' conda environment) from envs/requirements.lock.

The lock is the one list of exact versions; this script copies it into the conda
environment, so the two cannot disagree (tests/test_environment.py checks that they
do not).  Run it after updating the lock:  python envs/sync_env.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ENVS = Path(__file__).resolve().parent
LOCK = ENVS / "requirements.lock"
CONDA_ENV = ENVS / "medirl.yaml"

HEADER = """\
# Conda environment of every rule (snakemake --sdm conda).  GENERATED from
# envs/requirements.lock by envs/sync_env.py: edit the lock, then run the script.
# torch comes as the CPU build from PyTorch's index (on a GPU node, drop the
# extra index line to get the CUDA build of the same version).
name: medirl
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
"""

FOOTER = """\
# The medirl package itself is installed from the working tree by
# envs/medirl.post-deploy.sh, which Snakemake runs inside the new environment
# (then pip check).
"""


def locked(text: str) -> list[str]:
    """The ``name==version`` lines of a lock file (comments and blank lines dropped)."""
    lines = [line.split("#", 1)[0].strip() for line in text.splitlines()]
    return [line for line in lines if line]


def conda_env(lock_text: str) -> str:
    """The text of envs/medirl.yaml for a lock."""
    return HEADER + "".join(f"      - {pin}\n" for pin in locked(lock_text)) + FOOTER


def main() -> int:
    CONDA_ENV.write_text(conda_env(LOCK.read_text()))
    print(f"wrote {CONDA_ENV} from {LOCK}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
