# Rounds 1 and 2's candidates at 1000 training windows scored ONCE on the test windows, long
# after each round's choice was applied (config/tune.yaml, tune2.yaml; README, "How extended's
# settings were chosen"). These numbers choose nothing; issue 16 asks, for a target out of
# reach, for the validation and the test numbers of each thing tried.
#
#   snakemake --cores 2 --configfile config/round1_2_test.yaml
#   then the forecast-only candidates from the kept nets (README, "Rounds 1 and 2's candidates on
#   test": one `python -m medirl forecast --set ...` per candidate and split)
#
# Seed 0, the 2000 test windows per split of config/round3_6_test.yaml and round8_12_test.yaml,
# THÖR-MAGNI included (never tuned on). Each candidate as its round ran it, on the benchmark
# split's own 1000 training and 300 validation windows (which early stopping watches), the
# rounds' size. A candidate that differs from a net here only in forecast settings (timing,
# reduction, temperature, sample_temperature) is re-forecast from the kept net with `--set`
# (tests/test_train.py::test_forecast_settings_do_not_change_training).
subsets:
  seed_scale: null
  benchmark: null
  record_1000: {train: 1000, val: 300, test: 2000}

subset_variants:
  benchmark: null
  record_1000: [extended, r1_extended, r1_min_cell_005, r1_lr001_e20, r1_lattice_small, r1_width_32_16,
                r1_no_scene, r2_mirror, r2_cv_prior_05, r2_cv_prior_2]
subset_seeds:
  benchmark: null
  record_1000: [0]
seeds: [0]
# The nets the forecast-only candidates are re-forecast from: round 1's pre-tuning extended
# (round 1's timing expected_arc and reduction farthest) and round 1's choice, extended here
# (round 1's pass-2 expected_arc; round 2's temperature 0.7 and sample_temperature 1.3).
keep_models:
  variants: [extended, r1_extended]
  seeds: [0]
  subsets: [record_1000]

baselines:
  linear: null
  cvm_s: null

# The sampler the rounds ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # Round 1's choice (its pass 2 with the median), round 2's extended (config/tune2.yaml).
  extended: &r2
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
    cv_blend: 0.0
    early_stopping: true
    mirror: false
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  original: null
  # Round 1 (config/tune.yaml): the pre-tuning extended and its one-setting candidates.
  r1_extended: &r1
    cell_scale: 0.5
    forward_moves: 3
    side_moves: 2
    cells_forward: 36
    cells_side: 10
    min_cell_size: 0.01
    architecture: cellwise
    hidden_sizes: [64, 32]
    action_reward: true
    channels: [coords, sam, motion, history, scene]
    gamma: 1.0
    timing: median
    learning_rate: 0.002
    epochs: 12
    cv_blend: 0.0
    early_stopping: true
    mirror: false
  r1_min_cell_005: {<<: *r1, min_cell_size: 0.05}
  r1_lr001_e20: {<<: *r1, learning_rate: 0.001, epochs: 20}
  r1_lattice_small: {<<: *r1, cells_forward: 30, cells_side: 7}
  r1_width_32_16: {<<: *r1, hidden_sizes: [32, 16]}
  r1_no_scene: {<<: *r1, channels: [coords, sam, motion, history]}
  # Round 2 (config/tune2.yaml): its options that change training, on round 1's choice.
  r2_mirror: {<<: *r2, mirror: true}
  r2_cv_prior_05: {<<: *r2, cv_prior: 0.5}
  r2_cv_prior_2: {<<: *r2, cv_prior: 2.0}

stats:
  references: [cv, extended]

report:
  benchmark_subset: record_1000
  headline_subset: record_1000
  scene_figure_split: null
