# Quick study: every ablation of config/config.yaml at the smallest real sizes.
# Used by the end-to-end test (tests/test_workflow.py); a few minutes on 2 cores:
#   snakemake --cores 2 --configfile config/quick.yaml
# Deep-merged over config/config.yaml: lists replace, mappings merge, and an
# inherited subset set to null is removed.

splits:
  thor_magni: [scenario5]
  eth_ucy: [zara1]

subsets:
  seed_scale: null
  benchmark: null
  tiny: {train: 24, val: 8, test: 12}
  tiny_all: {train: 24, val: 8, test: null}   # every test window (zara1: 2253), as the benchmark subset
  tiny_val: {train: 24, val: 8, score_on: val}  # scored on validation windows, as config/tune.yaml's subsets

subset_variants:
  benchmark: null
  tiny_all: [original]
  tiny_val: [original]

subset_seeds:
  benchmark: null

keep_models:          # variants [original] and seeds [0] inherited
  subsets: [tiny]

report:
  benchmark_subset: tiny_all
  headline_subset: tiny

seeds: [0]

# Same variants as the default study (inherited), with narrow layers so that
# each training job takes seconds.
base:
  hidden_sizes: [64, 32]
  epochs: 2
  patience: 1
  batch_size: 8
  oversample: 40

ablations:
  no_hidden_layer: {hidden_sizes: [64]}   # the ablation's point at quick width: one layer
  extended: {epochs: 2, cells_forward: 24, cells_side: 6, hidden_sizes: [16]}   # a smaller lattice for seconds-long jobs
  # The extension's ablation (config/config.yaml, and extended_dense of config/benchmark.yaml) at
  # quick sizes: the king-move lattice spans quick's extended lattice (12 x 3 observed steps), the
  # dense net has quick's base width.
  extended_king_moves: {cells_forward: 12, cells_side: 3}
  extended_dense: {extends: extended_no_choice, architecture: dense, hidden_sizes: [64, 32], label: "Extended with the paper's dense network"}

stats:
  n_boot: 200
  n_perm: 200
