# Two studies at benchmark scale, scored on EVERY test window of the five ETH/UCY splits
# and of THOR-MAGNI, 3 seeds, beside the baselines (cv, linear, cv_sampled, cvm_s).
# Deep-merged over config/config.yaml:
#   snakemake --cores 2 --configfile config/benchmark.yaml
# (docs/results.md: the tables; docs/performance.md: the wall time on 2 cores.)
#
# - subset `benchmark`: original and extended, the benchmark table, on 4000 training windows
#   and every test window (config.yaml's default study runs extended alone there, on 2000
#   training windows).
# - subset `ablation`: the paper's ablation study at scale, EVERY ablation entry of
#   config/config.yaml (the paper's five, original, extended and the extension's ablation, with
#   extended_dense below) on 2000 training windows. The report judges the replication's hypotheses and what the
#   extension's parts do here (headline subset), where effects can be measured.
#   Only the benchmark table's part:
#     snakemake --cores 2 --configfile config/benchmark.yaml config/benchmark_table_only.yaml
subsets:
  seed_scale: null
  benchmark: {train: 4000, val: 500, test: null}
  ablation: {train: 2000, val: 500, test: null}
subset_variants:
  # extended_no_blend: the benchmark table's "MEDIRL alone" row, extended's network without the CV blend
  # extended_king_moves: the network extended may take its deterministic forecast from (deterministic_from);
  # extended_no_choice: extended's own network's deterministic forecast (it and extended_no_blend forecast with
  # extended's trained networks)
  benchmark: [original, extended, extended_no_blend, extended_king_moves, extended_no_choice]
subset_seeds:
  benchmark: [0, 1, 2]   # config.yaml runs the benchmark on seed 0 only
report:
  headline_subset: ablation   # config.yaml's headline is seed_scale, not run here
  benchmark_subset: benchmark
ablations:
  # One more part of the extension (config.yaml has the others): the paper's dense network.
  extended_dense: {extends: extended_no_choice, architecture: dense, hidden_sizes: [4096, 2048], label: "Extended with the paper's dense network"}
