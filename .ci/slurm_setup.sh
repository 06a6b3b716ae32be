#!/usr/bin/env bash
# Install a single-node SLURM cluster's software for tests/test_slurm.py.
#
# Idempotent and quiet: installs Debian's slurm-wlm + munge only when their
# daemons are missing, and the Snakemake SLURM executor plugin into the project
# venv only when it is not already at the pinned version.  The daemons are NOT
# started here: the session-scoped pytest fixture in tests/test_slurm.py writes
# its own slurm.conf into a temp folder and starts/stops munged, slurmctld and
# slurmd by process id, so nothing is left running after the tests.
#
# Usage: bash .ci/slurm_setup.sh [path/to/venv]   (default: .venv at the repo root)
set -euo pipefail

repo_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-$repo_root/.venv}"

# Plugin 2.8.0 is the version verified with snakemake 9.27.1 against Debian 12's
# SLURM 22.05 (job status via squeue, --slurm-no-account); its jobstep companion
# plugin comes in as a dependency.
plugin_pin="snakemake-executor-plugin-slurm==2.8.0"

need_apt=0
for bin in slurmctld slurmd munged sbatch sinfo; do
  command -v "$bin" >/dev/null 2>&1 || need_apt=1
done
if [ "$need_apt" = 1 ]; then
  if [ "$(id -u)" != 0 ]; then
    echo "slurm_setup: slurm-wlm/munge missing and not root; cannot apt-get install" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  # Lock timeout: other setup steps (or a person) may be running apt at the same time.
  apt-get -o DPkg::Lock::Timeout=600 update -qq
  # Debian's slurm-wlm/munge postinst scripts try to start services through
  # systemd/invoke-rc.d; with no init system that fails harmlessly, and the
  # test fixture starts the daemons itself.
  apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

if ! "$venv/bin/python" -m pip show snakemake-executor-plugin-slurm 2>/dev/null \
    | grep -qx "Version: ${plugin_pin##*==}"; then
  "$venv/bin/python" -m pip install -q "$plugin_pin"
fi

echo "slurm_setup: slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm), $(munged --version), $("$venv/bin/python" -m pip show snakemake-executor-plugin-slurm | grep ^Version)"
