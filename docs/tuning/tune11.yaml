# Round 11 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune11.yaml
#
# Rounds 9 and 10 each passed one candidate against today's extended, judged alone:
# `oversample: 1000` (round 9: clustered best-of-20 ADE -0.0076 m, deterministic -0.0004 m)
# and `min_cell_size: 0.1` (round 10: best-of-20 -0.0053 m, deterministic +0.0037 m). Round 11
# runs them together once (round 1's pass 2), with the two alone as the references.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only). extended's, cv's and cv_sampled's jobs are round 7's, the two
# winners' are rounds 9 and 10's (a study folder that ran those rounds keeps them; a fresh
# one reruns them).
#
# The rule (written here before the run): the pair replaces extended's settings if it passes
# round 9's rule against today's extended (one of the deterministic and the clustered
# best-of-20 5-split mean validation ADE lower by 0.005 m or more, the other not higher by
# 0.005 m or more) and is not higher than either winner alone by 0.005 m or more on either
# ADE. Otherwise the winner alone with the lower best-of-20 ADE is the choice (a tie goes to
# oversample: 1000, which leaves the deterministic forecast as it is).
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_oversample_1000, ext_min_cell_010, ext_min_cell_010_oversample_1000]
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
  ext_min_cell_010: {<<: *extended, min_cell_size: 0.1}
  ext_min_cell_010_oversample_1000: {<<: *extended, min_cell_size: 0.1, oversample: 1000}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
