# Full study, for a cluster or a GPU: every split, every window, five seeds.
#   snakemake --profile workflow/profiles/slurm --configfile config/full.yaml
# Deep-merged over config/config.yaml: the default subsets stay in the grid and
# `full` is added, so the table shows how the results scale with data.

seeds: [0, 1, 2, 3, 4]

subsets:
  full: {train: null, val: null, test: null}

base:
  # The paper's 50 epochs with early stopping; full splits need more patience.
  epochs: 50
  patience: 5

report:
  benchmark_subset: full     # the benchmark table on every test window, as published
