# Round 12 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune12.yaml
#
# Round 8 chose `mirror: true` (deterministic 5-split mean validation ADE -0.0126 m, the
# lowest of the candidates that passed; cv_prior 0.5 passed too, -0.0078 m, and is left
# for a later round by round 8's rule), and rounds 9 and 10 passed `oversample: 1000` and
# `min_cell_size: 0.1` (judged against today's extended, without the mirror; round 11
# runs those two together). Round 12 adds them to round 8's choice, one at a time, in the
# order of their best-of-20 gains: mirror + oversample 1000, then mirror + oversample 1000 +
# min_cell_size 0.1. Twice the training of today's extended (the mirror).
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only). extended's, cv's, cv_sampled's and ext_mirror's jobs are rounds 7's
# and 8's (a study folder that ran those rounds keeps them; a fresh one reruns them).
#
# The rule (written here before the run; round 9's, applied step by step): starting from
# round 8's choice (mirror), each addition is kept if it lowers one of the deterministic
# and the clustered best-of-20 5-split mean validation ADE by 0.005 m or more against the
# step before it, without raising the other by 0.005 m or more; the first addition that
# fails ends the sequence. The result is the next extended (config/config.yaml takes it
# with the rerun of the benchmark table and the default study, which its numbers need).
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_mirror, ext_mirror_oversample_1000, ext_mirror_oversample_1000_min_cell_010]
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
  ext_mirror: {<<: *extended, mirror: true}
  ext_mirror_oversample_1000: {<<: *extended, mirror: true, oversample: 1000}
  ext_mirror_oversample_1000_min_cell_010: {<<: *extended, mirror: true, oversample: 1000, min_cell_size: 0.1}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
