#!/usr/bin/env bash
# Run by Snakemake inside the freshly created conda env (envs/medirl.yaml), from
# the workflow's working directory (the repository root): install the medirl
# package from this working tree, its dependencies already pinned by the env
# (envs/requirements.lock), and check that they are consistent.
set -euo pipefail
python -m pip install --no-deps -e .
python -m pip check
