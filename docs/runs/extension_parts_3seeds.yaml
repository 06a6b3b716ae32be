# The extension's ablation at scale, three seeds: config/benchmark.yaml's `ablation` subset (2000
# training windows, every test window of the five ETH/UCY splits and THÖR-MAGNI) with `extended`
# and the entries that each remove one part of it, seeds 0, 1 and 2, beside the baselines.
# Test windows are scored once, for the table (docs/results.md, "The extension's parts at scale,
# three seeds", run at 626327a with six entries; extended_no_choice, and the choice of extended's
# deterministic forecast's network, came later); nothing is chosen from it.
#
#   git clone . ../parts3 && cd ../parts3 && \
#     snakemake --cores 2 --configfile config/benchmark.yaml docs/runs/extension_parts_3seeds.yaml
subsets:
  benchmark: null
subset_variants:
  benchmark: null
  ablation: [extended, extended_no_blend, extended_no_mirror, extended_no_scene, extended_king_moves,
             extended_dense, extended_no_clustering, extended_no_choice]
subset_seeds:
  benchmark: null
seeds: [0, 1, 2]
keep_models: null
report:
  headline_subset: ablation
  benchmark_subset: ablation
