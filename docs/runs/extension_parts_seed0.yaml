# The extension's ablation at scale, one seed: config/benchmark.yaml's `ablation` subset (2000
# training windows, every test window, the five ETH/UCY splits and THÖR-MAGNI) with `original`,
# `extended` and the six entries that each remove one part of `extended`, seed 0 only, and the
# report's benchmark table on the same subset. Test windows are scored once, for the table
# (docs/results.md, "What the extension's parts do at scale"); nothing is chosen from it.
#
#   git clone . ../parts && cd ../parts && \
#     snakemake --cores 2 --configfile config/benchmark.yaml docs/runs/extension_parts_seed0.yaml
subsets:
  benchmark: null
subset_variants:
  benchmark: null
  ablation: [original, extended, extended_no_blend, extended_no_mirror, extended_no_scene, extended_king_moves,
             extended_dense, extended_no_clustering]
subset_seeds:
  benchmark: null
seeds: [0]
keep_models: null
report:
  headline_subset: ablation
  benchmark_subset: ablation
