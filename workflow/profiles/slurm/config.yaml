# Snakemake profile: run the medirl study on a SLURM cluster.
#
#   snakemake --profile workflow/profiles/slurm [--configfile config/quick.yaml]
#
# Needs snakemake-executor-plugin-slurm (pinned in .ci/slurm_setup.sh; verified
# with 2.8.0 + snakemake 9.27.1 + SLURM 22.05). Run it on the login/submit node:
# each job becomes one sbatch submission that re-runs Snakemake for that job on a
# compute node, so the repository and the .venv must be on a shared filesystem.
# Guide, GPU use and measured timings: docs/slurm.md.
#
# Any key can be overridden on the command line, e.g.
#   --default-resources slurm_partition=gpu mem_mb=4000   (replaces the whole key)
#   --set-resources model:mem_mb=8000                      (one rule, one resource)

# Submit through the SLURM executor plugin instead of running jobs locally.
executor: slurm

# At most this many jobs queued or running in SLURM at once: the fan-out over
# split x variant x seed x subset makes hundreds of jobs in the default study,
# and this bounds what we put in the queue at one time.
jobs: 50

# Seconds to wait for an output file to appear on the submit host after the job
# finished on a node: shared filesystems (NFS, Lustre) publish files with delay.
latency-wait: 60

# Rules marked `localrules` (fetch_data: needs the network; report) run on the
# submit host with at most this many cores instead of being submitted.
local-cores: 1

# A job that died mid-write (node failure, time limit) leaves incomplete outputs;
# rerun them instead of stopping.
rerun-incomplete: true

# Keep going with independent jobs when one fails (one diverged seed should not
# cancel the other few hundred jobs), and print the failing job's log.
keep-going: true
show-failed-logs: true

# No `groups`: each baseline of a cell is its own job (rule baseline, one per cell and
# baseline), and the four of a cell can run in parallel, so a group job of a cell's draw and
# baselines would ask for the sum of their CPUs and memory (4 CPUs, 4000 MB) and pend forever
# on a 2-core node (reason PartitionConfig). A model job already trains and forecasts every
# seed of one variant in one cell (rule model). Do not pack several jobs into one
# (--group-components) for the same reason: their CPUs add up.

# Resources every job gets unless its rule or set-resources below says otherwise.
default-resources:
  # Partition to submit to. `debug` is the partition of the single-node test
  # cluster (tests/slurm/); on a real cluster put your site's CPU partition here
  # or override on the command line.
  slurm_partition: debug
  # Memory per job in MB (sbatch --mem). Small enough that both cores of a
  # 2-core, 24 GiB test node can run a job each.
  mem_mb: 1000
  # Wall-clock limit in minutes (sbatch --time); a job over it is killed.
  runtime: 30
  # On clusters that charge an account, uncomment (or pass
  # --slurm-no-account where the cluster has no accounting, like the test cluster):
  # slurm_account: my_project

# Threads per rule (sbatch --cpus-per-task; the job script then calls
# medirl.runtime.configure_threads(snakemake.threads)). Keep these equal to the
# `threads:` in workflow/rules/*.smk: torch's CPU reductions depend on the
# thread count, so equal threads give results bit-identical to a local
# `snakemake --cores N` run (tests/test_slurm.py checks exactly that).
set-threads:
  fetch_data: 1       # file copy + SHA-256, I/O bound (runs on the submit host)
  prepare_windows: 1  # windowing one split, numpy, seconds
  draw: 1             # one cell's subset of a split's windows, numpy
  baseline: 1         # constant velocity / linear fit, milliseconds per window
  model: 1            # MaxEnt training + forecasting of a variant's seeds: the expensive job; raise for `full`, see above
  aggregate: 1        # concatenating per-window CSVs into the tables
  report: 2           # figures (two processes) + HTML (on the submit host, within local-cores)

# Per-rule memory (MB), wall-clock limit (minutes) and partition. Peak memory
# measured on the quick study (benchmarks/*/max_rss): 75-620 MB per job.
set-resources:
  fetch_data:
    mem_mb: 500
    runtime: 30       # a download from the public sources may be slow
  prepare_windows:
    mem_mb: 2000      # univ has ~24k windows with their neighbours
    runtime: 15
  draw:
    mem_mb: 2000      # the split's windows are read whole, then drawn
    runtime: 10
  baseline:
    mem_mb: 1000
    runtime: 10
  model:
    mem_mb: 4000      # network 4096 -> 2048 hidden units + lattice features of a batch
    runtime: 450      # every seed of the subset (3 by default); the quick study takes seconds
    # A GPU per model job (training and forecasting run on the device of
    # `device:`): set `device: cuda` (or auto) in the config and uncomment one
    # of these, as your site asks for GPUs (sbatch --gres / --gpus), plus the
    # GPU partition:
    # gres: "gpu:1"
    # gpu: 1
    # slurm_partition: gpu
  aggregate:
    mem_mb: 2000
    runtime: 15
  report:
    mem_mb: 2000
    runtime: 15
