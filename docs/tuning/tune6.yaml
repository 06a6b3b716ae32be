# Round 6 of choosing extended's settings on VALIDATION windows only, on round 4's
# leave-one-scene-out validation (config/datasets.yaml's `<split>_loso` splits).
#
#   snakemake --cores 2 --configfile config/tune6.yaml
#
# The question: how many epochs. Today's extended stops on the validation loss (patience 3,
# at most 20 epochs) and keeps the best epoch's weights. On the benchmark splits that loss
# is the training scenes' own later frames, and it kept falling to the 20-epoch cap in most
# runs; on the held-out scenes of round 4 it was lowest after 2 to 10 epochs. Stopping on
# the held-out scene cannot be judged on it (it would tune the net on the windows that judge
# it, as round 4's `extended` row does), so the candidates train a fixed number of epochs
# (`early_stopping: false`: every epoch runs, the last weights are kept, the validation
# windows are only scored) and the count is the setting chosen here.
#
# Deep-merged over config/config.yaml like the rounds before, with round 4's draw (subset
# loso_4000: seed 0, 4000 training and up to 500 validation windows per split, `score_on:
# val`, ETH/UCY only), so round 4's `extended` and `cv` rows are restated.
#
# The rule (written here before the run): among the fixed counts 5, 10 and 20 the lowest
# 5-split mean validation ADE is the candidate (a difference under 0.005 m is a tie, which
# goes to fewer epochs); extended then trains that fixed count, unless today's early-stopped
# extended, which stopped on these very windows and so is favoured, is lower by 0.005 m or more.
splits:
  thor_magni: []
  eth_ucy: [eth_loso, hotel_loso, univ_loso, zara1_loso, zara2_loso]

subsets:
  seed_scale: null
  benchmark: null
  loso_4000: {train: 4000, val: 500, score_on: val}

subset_variants:
  benchmark: null
  loso_4000: [extended, ext_fixed_5, ext_fixed_10, ext_fixed_20]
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
  original: null
  ext_fixed_5: {<<: *extended, early_stopping: false, epochs: 5}
  ext_fixed_10: {<<: *extended, early_stopping: false, epochs: 10}
  ext_fixed_20: {<<: *extended, early_stopping: false, epochs: 20}

stats:
  references: [cv, extended]

report:
  benchmark_subset: loso_4000
  headline_subset: loso_4000
  scene_figure_split: null
