# The ablation study at benchmark scale: EVERY ablation entry of config/config.yaml (the
# paper's five, original and this project's extended) beside the baselines (cv, linear,
# cv_sampled), trained on 2000 windows per split, scored on EVERY test window of the five
# ETH/UCY splits and of THOR-MAGNI, 3 seeds.  The report judges the replication's
# hypotheses here (headline subset benchmark), where the effects can be measured.
# Deep-merged over config/config.yaml:
#   snakemake --cores 2 --configfile config/benchmark.yaml
# (README, "Benchmark": its wall time on 2 cores and its table.)
subsets:
  seed_scale: null
subset_variants:
  benchmark: null        # config.yaml runs only original and extended on the benchmark
subset_seeds:
  benchmark: [0, 1, 2]   # config.yaml runs the benchmark on seed 0 only
report:
  headline_subset: benchmark   # the only subset here (config.yaml's headline is seed_scale)
