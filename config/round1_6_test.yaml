# Rounds 1 to 6's candidates scored ONCE on the test windows, long after each round's choice
# was applied (config/tune.yaml ... tune6.yaml; README, "How extended's settings were chosen").
# These numbers choose nothing; issue 16 asks, for a target out of reach, for the validation
# and the test numbers of each thing tried.
#
#   snakemake --cores 2 --configfile config/round1_6_test.yaml
#   then the forecast-only candidates from the kept models (README, "Rounds 1 to 6's candidates
#   on test": one `python -m medirl forecast --set ...` per candidate and split)
#
# Seed 0, the 2000 test windows per split that config/round8_12_test.yaml scores (the test draw
# depends on the seed and its size only: every window of eth's 181 and hotel's 1053), THÖR-MAGNI
# included (never tuned on). Each candidate as its round ran it, on the benchmark split's own
# training windows at the round's training size and validation draw (which early stopping
# watches): rounds 1 and 2 on 1000 training and 300 validation windows (subset record_1000),
# round 2's 4000-window entries and rounds 3 to 6 on 4000 and 300 (record_4000; rounds 4 to 6
# validated on a held-out scene, which a net trained on the benchmark split cannot have).
# Candidates that differ from a net here only in forecast settings (PredictConfig: timing,
# reduction, temperature, sample_temperature, cv_blend) are not trained again: their nets are
# kept (keep_models) and re-forecast with `--set`, the same network by construction
# (tests/test_train.py::test_forecast_settings_do_not_change_training).
subsets:
  seed_scale: null
  benchmark: null
  record_1000: {train: 1000, val: 300, test: 2000}
  record_4000: {train: 4000, val: 300, test: 2000}

subset_variants:
  benchmark: null
  record_1000: [r1_extended, r1_min_cell_005, r1_lr001_e20, r1_lattice_small, r1_width_32_16, r1_no_scene,
                r1_chosen_median, r2_mirror, r2_cv_prior_05, r2_cv_prior_2]
  record_4000: [extended, r2_extended_4000, r5_no_scene, r6_fixed_5, r6_fixed_20]
subset_seeds:
  benchmark: null
  record_1000: [0]
  record_4000: [0]
seeds: [0]
# The nets the forecast-only candidates are re-forecast from: round 1's pre-tuning extended
# (timing expected_arc, reduction farthest), round 1's choice (pass 2's expected_arc; round 2's
# temperature 0.7 and sample_temperature 1.3) and round 2's choice on 4000 windows (round 2's
# sample_temperature 1.5 and 2.0; round 3's cv_blend 0.25, 0.5 and 0.75, the 0.5 being rounds 4
# to 6's early-stopped extended).
keep_models:
  variants: [r1_extended, r1_chosen_median, r2_extended_4000]
  seeds: [0]
  subsets: [record_1000, record_4000]

baselines:
  linear: null
  cvm_s: null

# The sampler the rounds ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # Round 6's choice, 10 fixed epochs (rounds 7 and 8's reference: config/round8_12_test.yaml's
  # extended, the same settings and training draw, so the same network): the reference here.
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
  # Round 1's pass 2 (median, chosen) = round 2's extended (config/tune2.yaml).
  r1_chosen_median: &r2
    <<: *r1
    learning_rate: 0.001
    epochs: 20
    cells_forward: 30
    cells_side: 7
    hidden_sizes: [32, 16]
  # Round 2 (config/tune2.yaml): its options that change training.
  r2_mirror: {<<: *r2, mirror: true}
  r2_cv_prior_05: {<<: *r2, cv_prior: 0.5}
  r2_cv_prior_2: {<<: *r2, cv_prior: 2.0}
  # Round 2's choice, 4000 training windows (= round 3's extended, cv_blend 0).
  r2_extended_4000: *r2
  # Rounds 5 and 6 (config/tune5.yaml, tune6.yaml) on round 3's cv_blend 0.5.
  r5_no_scene: {<<: *r2, cv_blend: 0.5, channels: [coords, sam, motion, history]}
  r6_fixed_5: {<<: *r2, cv_blend: 0.5, early_stopping: false, epochs: 5}
  r6_fixed_20: {<<: *r2, cv_blend: 0.5, early_stopping: false, epochs: 20}

stats:
  references: [cv, extended]

report:
  benchmark_subset: record_4000
  headline_subset: record_4000
  scene_figure_split: null
