# Round 5 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune5.yaml
#
# The question: the `scene` channels (walkable-area maps) were kept in round 1 on in-scene
# validation (without them, +0.013 m), where the net is validated on the very maps it
# trained on. On a held-out scene it sees a map it never trained on, which is what every
# test split asks; this round asks whether the channels still help there. `original` (the
# paper's network) runs as a reference row: round 1's in-scene validation had it ahead of
# the then `extended` on ADE. Neither is scored on a test window.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only), so round 4's `extended` and `cv` rows are restated and reproduced.
#
# The rule (written here before the run, round 1's): the lowest 5-split mean validation ADE
# wins, but a change from today's channels needs a margin of at least 0.005 m; smaller
# differences are ties, and a tie goes to the fewer channels.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_no_scene, original]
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
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  ext_no_scene: {<<: *extended, channels: [coords, sam, motion, history]}

stats:
  references: [cv, original, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
