# Round 4 of choosing extended's settings on VALIDATION windows only: the first round on
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune4.yaml
#
# Why a new protocol: rounds 1-3 validated on the later frames (val/ files) of the very
# scenes the net trained on, so they could not see how a setting fares on a scene unlike
# the training ones, which is what every test split asks. Here each split holds one more
# benchmark scene out of training (the next one in the order eth, hotel, univ, zara1,
# zara2, eth) and validates on that scene's val/ file alone: the same frames rounds 1-3
# validated on, now unseen in training. The nets trained here are for choosing only.
#
# Deep-merged over config/config.yaml like the rounds before: seed 0, `score_on: val`
# (no test window is drawn, forecast or scored), ETH/UCY only (THOR-MAGNI is the untuned
# check). 4000 training windows (round 2's choice) and up to 500 validation windows per
# split (every one where the held-out val/ file has fewer: eth_loso 293, univ_loso 311,
# zara2_loso 80).
#
# The option revisited: `cv_blend` w (round 3 chose 0.5 on in-scene validation), the
# deterministic forecast (1 - w) x the policy's + w x constant velocity per step.
#
# The rule (written here before the run, round 1's): the weight with the lowest 5-split
# mean validation ADE wins, but a change from today's w = 0.5 needs a margin of at least
# 0.005 m; smaller differences are ties and keep w = 0.5.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_cvb_0, ext_cvb_025, ext_cvb_075]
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
    epochs: 20
    # frozen: the round ran without these (config/config.yaml's extended has them since)
    early_stopping: true
    mirror: false
  original: null
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  ext_cvb_0: {<<: *extended, cv_blend: 0.0}
  ext_cvb_025: {<<: *extended, cv_blend: 0.25}
  ext_cvb_075: {<<: *extended, cv_blend: 0.75}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
