# Round 10 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune10.yaml
#
# The smallest lattice cell (`min_cell_size`). The cell is max(cell_scale x the last observed
# step, min_cell_size), and the moves reach 0 to 1.5 x the observed step per 0.4 s: a
# pedestrian observed slow cannot be forecast to walk off at a normal pace. Round 7's
# validation windows (extended against cv and cv_sampled, per window, by the speed at the
# last observed step) show where extended loses: on the agents slower than 0.5 m/s, its
# clustered best-of-20 ADE is above cv_sampled's on the students crowd (hotel_loso: 0.228 and
# 0.270 against 0.192 and 0.208 for the agents below 0.2 and at 0.2-0.5 m/s; 218 of 500
# windows) and its deterministic ADE above constant velocity's there and on the standing
# agents of the zara1 and zara2 frames. A floor on the cell gives every slow agent the moves
# of one walking at `min_cell_size / (cell_scale x 0.4 s)` or more, at a coarser resolution.
# Round 1 tried 0.05 (0.25 m/s) on in-scene validation only (+0.003 m, a tie). Candidates,
# each against today's extended (0.01): 0.1 (0.5 m/s) and 0.16 (0.8 m/s).
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only). extended's, cv's and cv_sampled's jobs are round 7's (a study
# folder that ran config/tune7.yaml keeps them; a fresh one reruns them).
#
# The rule (written here before the run, round 9's): the setting changes the deterministic
# forecast and the sampled ones alike, so a candidate replaces 0.01 only if it lowers the
# 5-split mean validation ADE of one of them (deterministic, or clustered best-of-20) by
# 0.005 m or more without raising the other's by 0.005 m or more; smaller differences are
# ties, which go to today's setting. If both pass, the one with the lower deterministic ADE
# wins unless the difference between them is a tie, which goes to the lower best-of-20 ADE.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_min_cell_010, ext_min_cell_016]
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
  ext_min_cell_010: {<<: *extended, min_cell_size: 0.1}
  ext_min_cell_016: {<<: *extended, min_cell_size: 0.16}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
