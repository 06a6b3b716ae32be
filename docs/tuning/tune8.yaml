# Round 8 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune8.yaml
#
# Three candidates, each against today's extended (round 6's 10 fixed epochs):
# - `mirror: true`: every training window and its left-right flip in the agent frame.
#   Round 2 judged it on in-scene validation only (a tie, -0.004 m); an augmentation is
#   meant for scenes unlike the training ones, which only held-out scenes can show.
#   Twice the training.
# - `cv_prior: 0.5`: the learned constant-velocity move prior (initial weight 0.5, round
#   2's better value), likewise judged on in-scene validation only (a tie); a prior is
#   meant for what the training scenes do not teach.
# - `ensemble_size: 3` with `goal_reward: true`: round 7's two options that lowered the
#   held-out FDE or ADE, together (round 7 left combinations to a later round). Three
#   times the training.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only). extended's, cv's and cv_sampled's jobs are round 7's (a study
# folder that ran config/tune7.yaml keeps them; a fresh one reruns them).
#
# The rule (written here before the run, round 1's): a candidate replaces today's extended
# only if its 5-split mean validation ADE is lower by 0.005 m or more (smaller differences
# are ties, which go to the cheaper setting, today's); if more than one passes, the lowest
# wins, and combinations are left to a later round.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_mirror, ext_cv_prior_05, ext_ensemble_goal]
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
  ext_cv_prior_05: {<<: *extended, cv_prior: 0.5}
  ext_ensemble_goal: {<<: *extended, ensemble_size: 3, goal_reward: true}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
