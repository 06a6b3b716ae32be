# Rounds 2 (its 4000-window part) to 6's candidates scored ONCE on the test windows, long after
# each round's choice was applied (config/tune2.yaml ... tune6.yaml; README, "How extended's
# settings were chosen"). These numbers choose nothing; issue 16 asks, for a target out of
# reach, for the validation and the test numbers of each thing tried.
#
#   snakemake --cores 2 --configfile config/round3_6_test.yaml
#   then the forecast-only candidates from the kept nets (README, "Rounds 2 to 6's candidates on
#   test": one `python -m medirl forecast --set ...` per candidate and split)
#
# Seed 0, the 2000 test windows per split that config/round8_12_test.yaml scores (the test draw
# depends on the seed and its size only: every window of eth's 181 and hotel's 1053), THÖR-MAGNI
# included (never tuned on). Each candidate as its round ran it, trained on the benchmark split's
# own 4000 training windows, early stopping (where on) watching 300 validation windows of the
# training scenes as in rounds 2 and 3 (rounds 4 to 6 validated on a held-out scene, which a net
# trained on the benchmark split cannot have). A candidate that differs from a net here only in
# forecast settings (PredictConfig: sample_temperature, cv_blend, oversample) is not trained
# again: the net is kept (keep_models) and re-forecast with `--set`, the same network by
# construction (tests/test_train.py::test_forecast_settings_do_not_change_training).
subsets:
  seed_scale: null
  benchmark: null
  record_4000: {train: 4000, val: 300, test: 2000}

subset_variants:
  benchmark: null
  record_4000: [extended, r3_extended, r5_no_scene, r6_fixed_5, r6_fixed_20]
subset_seeds:
  benchmark: null
  record_4000: [0]
seeds: [0]
# The nets the forecast-only candidates are re-forecast from: round 3's extended (round 2's
# choice: sample_temperature 1.5 and 2.0 of round 2's pass 2; cv_blend 0.25, 0.5 and 0.75 of
# round 3, the 0.5 being rounds 4 to 6's early-stopped extended) and round 6's choice, extended
# (round 9's oversample 1000 and 2000).
keep_models:
  variants: [extended, r3_extended]
  seeds: [0]
  subsets: [record_4000]

baselines:
  linear: null
  cvm_s: null

# The sampler the rounds ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # Round 6's choice, 10 fixed epochs: rounds 7 and 8's reference (config/round8_12_test.yaml's
  # extended: the same settings and training draw, so the same network and the same errors).
  extended:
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
  # Round 3's extended (config/tune3.yaml): round 1's choice on round 2's 4000 windows, early
  # stopping on the validation loss (at most 20 epochs), no blend.
  r3_extended: &r3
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
  # Round 5 (config/tune5.yaml) and round 6 (config/tune6.yaml), on round 3's cv_blend 0.5.
  r5_no_scene: {<<: *r3, cv_blend: 0.5, channels: [coords, sam, motion, history]}
  r6_fixed_5: {<<: *r3, cv_blend: 0.5, early_stopping: false, epochs: 5}
  r6_fixed_20: {<<: *r3, cv_blend: 0.5, early_stopping: false, epochs: 20}

stats:
  references: [cv, extended]

report:
  benchmark_subset: record_4000
  headline_subset: record_4000
  scene_figure_split: null
