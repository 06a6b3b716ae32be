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

# Plugin 2.8.0 + its jobstep companion 0.6.1 are the versions verified with
# snakemake 9.27.1 against Debian 12's SLURM 22.05 (job status via squeue,
# --slurm-no-account). jobstep is pinned too because it runs the job on the
# node, and 0.6.1 changed its environment handling (see docs/slurm.md).
plugin_pins=(snakemake-executor-plugin-slurm==2.8.0 snakemake-executor-plugin-slurm-jobstep==0.6.1)

installed() {  # installed PACKAGE...: all given Debian packages are installed
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || return 1
  done
}

if ! installed slurm-wlm munge; then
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

for pin in "${plugin_pins[@]}"; do
  if ! "$venv/bin/python" -m pip show "${pin%%==*}" 2>/dev/null | grep -qx "Version: ${pin##*==}"; then
    "$venv/bin/python" -m pip install -q "${plugin_pins[@]}"
    break
  fi
done

echo "slurm_setup: slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm), $(/usr/sbin/munged --version)," \
  "$("$venv/bin/python" -m pip list 2>/dev/null | awk '/^snakemake-executor-plugin-slurm/ {printf "%s %s ", $1, $2}')"
