# Over config/benchmark.yaml: drop the ablation study, keep the benchmark table's subset
# (original, extended and the baselines, 4000 training windows, 3 seeds, every test window).
#   snakemake --cores 2 --configfile config/benchmark.yaml config/benchmark_table_only.yaml
subsets:
  ablation: null
report:
  headline_subset: benchmark
