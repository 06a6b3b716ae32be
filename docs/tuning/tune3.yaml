# Round 3 of choosing extended's settings on VALIDATION windows only (issue 16's
# "constant velocity as a prior, not a rival": a mixture weight chosen on validation).
#
#   snakemake --cores 2 --configfile config/tune3.yaml
#
# Deep-merged over config/config.yaml, like config/tune.yaml and config/tune2.yaml: the
# same protocol (seed 0, every subset `score_on: val`, so no test window is drawn,
# forecast or scored; ETH/UCY only, THOR-MAGNI is the untuned check) and round 2's draw at
# the chosen training size (4000 training, 300 validation windows per split: round 2's
# `tune_4000`, whose `extended` row this round's `extended` restates and reproduces).
#
# The option: `cv_blend` w, the deterministic forecast (1 - w) x the policy's + w x constant
# velocity per step (medirl.predict; forecast only, so every candidate trains the same net
# and only the deterministic forecast, and through it the K-means set's deterministic
# member, differ).
#
# The rule (written here before the run, round 1's): the weight with the lowest 5-split
# mean validation ADE wins, but a change from today's w = 0 needs a margin of at least
# 0.005 m; smaller differences are ties and go to w = 0 (the policy alone). Every nonzero
# weight costs the same, so among them the lowest mean validation ADE is the candidate.
splits:
  thor_magni: []
  eth_ucy: [eth, hotel, univ, zara1, zara2]

subsets:
  seed_scale: null
  benchmark: null
  tune_4000: {train: 4000, val: 300, score_on: val}

subset_variants:
  benchmark: null
  tune_4000: [extended, ext_cvb_025, ext_cvb_05, ext_cvb_075]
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
  # Rounds 1 and 2's choice (config/config.yaml's extended at the commit that added this file).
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
    learning_rate: 0.001
    epochs: 20
    # frozen: the round ran without these (config/config.yaml's extended has them since)
    cv_blend: 0.0
    early_stopping: true
    mirror: false
  original: null
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  ext_cvb_025: {<<: *extended, cv_blend: 0.25}
  ext_cvb_05: {<<: *extended, cv_blend: 0.5}
  ext_cvb_075: {<<: *extended, cv_blend: 0.75}

stats:
  references: [cv, extended]

report:
  benchmark_subset: tune_4000
  headline_subset: tune_4000
  scene_figure_split: null
