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
#   config/config.yaml (the paper's five, original and extended) on 2000 training windows, and the
#   extension's ablation below. The report judges the replication's hypotheses and what the
#   extension's parts do here (headline subset), where effects can be measured.
#   Only the benchmark table's part:
#     snakemake --cores 2 --configfile config/benchmark.yaml config/benchmark_table_only.yaml
subsets:
  seed_scale: null
  benchmark: {train: 4000, val: 500, test: null}
  ablation: {train: 2000, val: 500, test: null}
subset_variants:
  # extended_no_blend: the benchmark table's "MEDIRL alone" row, extended's network without the CV blend
  benchmark: [original, extended, extended_no_blend]   # config.yaml's default study runs extended alone there
subset_seeds:
  benchmark: [0, 1, 2]   # config.yaml runs the benchmark on seed 0 only
report:
  headline_subset: ablation   # config.yaml's headline is seed_scale, not run here
  benchmark_subset: benchmark

# The extension's ablation: each entry is extended with one part removed (the rest of extended as
# config/config.yaml has it; the report pairs each with extended on the same windows and seeds,
# "What the extension's parts do"). extended_no_scene does not run on THOR-MAGNI, which has no
# scene maps. The king-move lattice spans extended's: 15 observed steps ahead, 4 to each side, 1 back.
ablations:
  extended_no_blend: {extends: extended, cv_blend: 0.0, label: "Extended without the CV blend"}
  extended_no_mirror: {extends: extended, mirror: false, label: "Extended without mirror augmentation"}
  extended_no_scene: {extends: extended, channels: [coords, sam, motion, history], label: "Extended without the scene channels"}
  extended_king_moves: {extends: extended, cell_scale: 1.0, forward_moves: 1, side_moves: 1, cells_forward: 15,
                        cells_side: 4, cells_back: 1, label: "Extended on the paper's king-move lattice"}
  extended_dense: {extends: extended, architecture: dense, hidden_sizes: [4096, 2048], label: "Extended with the paper's dense network"}
  extended_no_clustering: {extends: extended, reduction: none, label: "Extended without K-means of its draws"}
