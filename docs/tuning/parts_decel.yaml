# Validation round "parts and deceleration": which part of `extended` forecasts a pedestrian who
# slows down worse than `original` does? On VALIDATION windows only (the `<split>_loso` splits'
# held-out training scene), like every round of docs/tuning.md:
#
#   git clone . ../parts_decel && cd ../parts_decel && snakemake --cores 2 --configfile docs/tuning/parts_decel.yaml
#
# A diagnosis at a small training size (500 windows, seed 0): each entry is `extended` with one
# part removed (the extension's ablation of config/benchmark.yaml), beside `original`, scored on
# up to 500 validation windows per split. The windows are binned by their speed change over the
# horizon (medirl.conditions: decelerating below -0.2 m/s), and each method's ADE is pooled over
# the five splits' validation windows of each bin.
#
# The rule, written before the run:
#   1. The gap is extended's pooled validation ADE on decelerating windows minus original's.
#   2. A part "loses deceleration" when removing it lowers extended's pooled decelerating-window
#      ADE by at least 0.005 m (about one seed's noise on these draws); the part whose removal
#      lowers it most is named first. Smaller differences are ties: no part is named.
#   3. Removing a part is a candidate change of `extended` only if it also does not raise the
#      pooled validation ADE over all windows by 0.005 m or more; such a candidate is then judged
#      by the round rule of docs/tuning.md at that rule's size (4000 training windows) before
#      `extended` changes. This round alone changes nothing.
# `cv_blend` is fixed at 0.5 here: a fitted weight would be fitted on the windows that score it.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  parts_val: {train: 500, val: 500, score_on: val}

subset_variants:
  benchmark: null
  parts_val: [original, extended, extended_no_blend, extended_no_mirror, extended_no_scene,
              extended_king_moves, extended_dense]
subset_seeds:
  benchmark: null
seeds: [0]
keep_models: null

baselines:
  linear: null
  cvm_s: null
  cv_sampled: null

ablations:
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  extended: {cv_blend: 0.5}
  extended_no_blend: {extends: extended, cv_blend: 0.0}
  extended_no_mirror: {extends: extended, mirror: false}
  extended_no_scene: {extends: extended, channels: [coords, sam, motion, history]}
  extended_king_moves: {extends: extended, cell_scale: 1.0, forward_moves: 1, side_moves: 1, cells_forward: 15,
                        cells_side: 4, cells_back: 1}
  extended_dense: {extends: extended, architecture: dense, hidden_sizes: [4096, 2048]}

stats:
  references: [cv, original, extended]

report:
  benchmark_subset: parts_val
  headline_subset: parts_val
  scene_figure_split: null
