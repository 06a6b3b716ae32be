# Template of a validation round: choosing a setting of `extended` on VALIDATION
# windows only (docs/tuning.md says how the shipped settings were chosen this way).
#
#   snakemake --cores 2 --configfile config/tune.yaml
#
# Deep-merged over config/config.yaml. Its one subset is `score_on: val`: every method
# is trained on training windows of the training scenes and forecast and scored on
# validation windows drawn from the held-out training scene of each split (the
# `<split>_loso` splits of config/datasets.yaml); no test window is drawn, forecast or
# scored. THÖR-MAGNI is left out.
#
# To run a round: copy this file, write the rule below BEFORE the run, list each
# candidate as `extended` with one setting changed, run, read the validation numbers in
# results/tables/splits.csv (split "mean") and apply the rule. Record the round in
# docs/tuning.md.
#
# The rule:
#   a candidate replaces `extended` when it lowers the 5-split mean validation ADE of the
#   deterministic forecast or of the clustered best-of-20 by at least 0.005 m, without
#   raising the other by 0.005 m or more; smaller differences are ties, and a tie goes to
#   the simpler or cheaper value. Candidates are added one at a time in the order of their
#   gains; the first that fails ends the round.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  validation: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  validation: [extended, extended_candidate]
subset_seeds:
  benchmark: null
seeds: [0]
keep_models: null

baselines:
  linear: null
  cvm_s: null

ablations:
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  original: null
  extended_no_choice: null   # the same as this file's extended, which chooses no other network
  extended_no_mirror: null   # the extension's parts that extend extended_no_choice (a round runs none of them)
  extended_no_scene: null
  extended_king_moves: null
  # config/config.yaml's extended, restated so that the round reruns the settings it judged
  # whatever config.yaml's extended becomes later, with a fixed cv_blend: 0.5 in place of
  # `fit` (a weight fitted on the validation windows would be fitted on the windows that score
  # it; the startup checks refuse it on a val-scored subset).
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
    deterministic_from: []   # config.yaml's choice among networks is made on validation windows too
    learning_rate: 0.001
    epochs: 10
    early_stopping: false
    mirror: true
  # One candidate: extended with one setting changed. Replace `mirror: false` by the
  # setting this round judges, and add one entry per candidate.
  extended_candidate: {<<: *extended, mirror: false}

stats:
  references: [cv, extended]

report:
  benchmark_subset: validation
  headline_subset: validation
  scene_figure_split: null
