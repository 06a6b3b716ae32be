# The benchmark of issue 10's targets: the paper's model (original) and this project's
# extension (extended) beside the baselines (cv, linear, cv_sampled), trained on 2000
# windows per split, scored on EVERY test window of the five ETH/UCY splits and on
# THOR-MAGNI, 3 seeds.  Deep-merged over config/config.yaml:
#   snakemake --cores 2 --configfile config/benchmark.yaml
# (about an hour on 2 cores, most of it forecasting univ's 24 334 windows.)
subsets:
  seed_scale: null
subset_seeds:
  benchmark: [0, 1, 2]   # config.yaml runs the benchmark on seed 0 only
ablations:
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
report:
  headline_subset: benchmark   # the only subset here (config.yaml's headline is seed_scale)
