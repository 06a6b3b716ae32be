# Round 7's candidates scored ONCE on the test windows, after round 7's choice was written
# (config/tune7.yaml: none of the three passed the 0.005 m margin on validation, so extended
# is unchanged). These numbers choose nothing; issue 16 asks, for a target out of reach, for
# the validation and the test numbers of each thing tried.
#
#   snakemake --cores 2 --configfile config/round7_test.yaml
#
# Seed 0, the benchmark subset as config/config.yaml had it then (4000 training windows, every
# test window; frozen here) and its 8000-window twin, THÖR-MAGNI included (never tuned on); extended restated
# as config/config.yaml had it then, so its rows equal that commit's default study's.
subsets:
  seed_scale: null
  benchmark: {train: 4000, val: 500, test: null}   # frozen: config/config.yaml's default study samples it since
  benchmark_8000: {train: 8000, val: 500, test: null}

subset_variants:
  benchmark: [extended, ext_ensemble_3, ext_goal]
  benchmark_8000: [extended]
subset_seeds:
  benchmark: [0]
seeds: [0]
keep_models: null

baselines:
  linear: null
  cvm_s: null

# The sampler the round ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # config/config.yaml's extended, anchored for the candidates.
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
  benchmark_subset: benchmark
  headline_subset: benchmark
  scene_figure_split: null
