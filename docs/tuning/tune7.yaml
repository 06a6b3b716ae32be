# Round 7 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune7.yaml
#
# Three of issue 16's options not tried before, each against today's extended (10 fixed
# epochs, round 6):
# - a seed ensemble (`ensemble_size: 3`): three networks trained independently from their
#   own seeds, their rewards averaged (medirl.model.RewardEnsemble); three times the training;
# - a goal (`goal_reward: true`): a learned reward of the state the path ends in after the
#   12 moves, beside the rewards along the path (medirl.model, "Goal reward");
# - more training data: 8000 training windows instead of 4000 (subset loso_8000; the
#   validation draw does not depend on the training size, so both subsets score the same
#   windows; a pool smaller than 8000 is taken whole); about twice the training.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only).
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
  loso_8000: {train: 8000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_ensemble_3, ext_goal]
  loso_8000: [extended]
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
  ext_ensemble_3: {<<: *extended, ensemble_size: 3}
  ext_goal: {<<: *extended, goal_reward: true}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
