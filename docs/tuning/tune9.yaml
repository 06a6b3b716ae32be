# Round 9 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune9.yaml
#
# How many rollouts a forecast is made of (`oversample`, 200 since before round 1, never
# tuned): the per-step geometric median of the first `oversample` rollouts is the policy's
# deterministic forecast (`timing: median`), and K-means reduces the same rollouts to the
# 19 sampled forecasts beside it. Every window already draws `kde_samples` = 2000 rollouts
# for the KDE-NLL, so more of them cost only the median and the clustering. P2T (Deo &
# Trivedi 2020) clusters 1000. Candidates, each against today's extended: 1000 and 2000.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only). extended's, cv's and cv_sampled's jobs are round 7's (a study
# folder that ran config/tune7.yaml keeps them; a fresh one reruns them). cv_sampled keeps
# 200 here; if a candidate is chosen, config/config.yaml sets it in `base`, so every
# forecaster (cv_sampled included) shares it, as the sampler always is shared.
#
# The rule (written here before the run): the setting changes the deterministic forecast and
# the sampled ones alike, so a candidate replaces 200 only if it lowers the 5-split mean
# validation ADE of one of them (deterministic, or clustered best-of-20) by 0.005 m or more
# without raising the other's by 0.005 m or more; smaller differences are ties, which go
# to the cheaper setting (fewer rollouts). If both pass, the one with the lower best-of-20
# ADE wins unless the difference between them is a tie, which goes to 1000.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_oversample_1000, ext_oversample_2000]
subset_seeds:
  benchmark: null
seeds: [0]
keep_models: null

baselines:
  linear: null
  cvm_s: null

# The sampler the round ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # Today's extended (config/config.yaml's at the commit that added this file).
  extended: &extended
    cell_scale: 0.5
    forward_moves: 3
    side_moves: 2
    cells_forward: 30
    cells_side: 7
    min_cell_size: 0.01
    architecture: cellwise
    hidden_sizes: [32, 16]
    action_reward: true
    channels: [coords, sam, motion, history, scene]
    gamma: 1.0
    timing: median
    cv_blend: 0.5
    learning_rate: 0.001
    epochs: 10
    early_stopping: false
    mirror: false  # frozen: the round ran without it (config/config.yaml's extended has it since)
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  original: null
  ext_oversample_1000: {<<: *extended, oversample: 1000}
  ext_oversample_2000: {<<: *extended, oversample: 2000}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
