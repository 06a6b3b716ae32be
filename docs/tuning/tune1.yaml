# Choosing extended's settings on VALIDATION windows only (issue 14's protocol).
#
#   snakemake --cores 2 --configfile config/tune.yaml
#
# Deep-merged over config/config.yaml. Every subset here is `score_on: val`: each
# method (the candidates, original and the baselines) is trained on training windows
# of the split's training scenes and forecast and scored on validation windows of those
# same scenes; no test window is drawn, forecast or scored (tests/test_workflow.py).
# THOR-MAGNI is left out: it is the untuned check of the benchmark run.
#
# Each candidate below is the pre-tuning `extended` with ONE setting changed.  The validation ADE/FDE per split and on the
# 5-split mean: results/tables/splits.csv (split "mean"), and the report
# (results/report.html, its benchmark table on the `tune` subset).
#
# The rule that chooses (README, "How extended's settings were chosen"):
#   for each setting, the value with the lowest 5-split mean validation ADE wins, but a
#   change from the current value needs a margin of at least 0.005 m (one seed's noise
#   on a 300-window validation draw); smaller differences are ties, and a tie goes to
#   the simpler or cheaper value (fewer channels, fewer epochs, smaller lattice or
#   network).  Sampler settings (reduction) are judged on best-of-20 ADE instead.
#   The chosen combination is then run once more on validation (`extended_chosen`)
#   before the benchmark scores it once on test.
splits:
  thor_magni: []
  eth_ucy: [eth, hotel, univ, zara1, zara2]

subsets:
  seed_scale: null
  benchmark: null
  # 1000 training windows (half the benchmark's 2000, to fit the candidates into about
  # half an hour on 2 cores) and 300 validation windows per split, scored on validation.
  tune: {train: 1000, val: 300, score_on: val}

subset_variants:
  benchmark: null
subset_seeds:
  benchmark: null
seeds: [0]
keep_models: null

# The sampler the round ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # extended as it was before this tuning (restated, so that this overlay reproduces the
  # README's validation table whatever config/config.yaml's extended says now), so that
  # every candidate below can take it whole (YAML merge key) and change one setting.
  # config/config.yaml's extended is the choice of pass 2 (ext_chosen_median).
  extended: &extended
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
    # frozen: the round ran without these (config/config.yaml's extended has them since)
    cv_blend: 0.0
    early_stopping: true
    mirror: false
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  # original stays (the paper's model, for the report's paired columns); extended is the pre-tuning setting.
  ext_min_cell_005: {<<: *extended, min_cell_size: 0.05}
  ext_timing_arc: {<<: *extended, timing: expected_arc}
  ext_lr001_e20: {<<: *extended, learning_rate: 0.001, epochs: 20}
  ext_lattice_small: {<<: *extended, cells_forward: 30, cells_side: 7}
  ext_width_32_16: {<<: *extended, hidden_sizes: [32, 16]}
  ext_no_scene: {<<: *extended, channels: [coords, sam, motion, history]}
  ext_farthest: {<<: *extended, reduction: farthest}
  # Pass 2: the winners of pass 1 together (learning rate 0.001 for 20 epochs, the
  # 30 x 7 lattice, the [32, 16] network; timing tied, so both timings), confirmed on
  # validation before the benchmark scores the chosen one once on test.
  ext_chosen_arc:
    <<: *extended
    learning_rate: 0.001
    epochs: 20
    cells_forward: 30
    cells_side: 7
    hidden_sizes: [32, 16]
    timing: expected_arc
  ext_chosen_median:
    <<: *extended
    learning_rate: 0.001
    epochs: 20
    cells_forward: 30
    cells_side: 7
    hidden_sizes: [32, 16]
    timing: median

stats:
  # Every candidate is paired with today's extended (vs_extended_* columns of summary.csv).
  references: [original, cv, extended]

report:
  benchmark_subset: tune
  headline_subset: tune
  scene_figure_split: null
