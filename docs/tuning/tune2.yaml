# Round 2 of choosing extended's settings on VALIDATION windows only (issue 16's options).
#
#   snakemake --cores 2 --configfile config/tune2.yaml
#
# Deep-merged over config/config.yaml, like config/tune.yaml (round 1, whose choice is
# today's extended): the same protocol and the same draws (1000 training, 300 validation
# windows per split, seed 0, every subset `score_on: val`, so no test window is drawn,
# forecast or scored), ETH/UCY only (THOR-MAGNI is the untuned check).
#
# Each candidate is round 1's choice (restated below as `extended`, so that this overlay
# reproduces the README's round-2 table whatever config/config.yaml's extended says later)
# with ONE of issue 16's options changed.  `tune_4000` trains the same extended on 4000
# windows and scores it on the same 300 validation windows (the validation draw does not
# depend on the training size: medirl.data.subsets.select_subset), for "more data".
#
# The rule (written here before the run, the same as round 1's; README, "How extended's
# settings were chosen"): for each option, the value with the lowest 5-split mean
# validation ADE wins, but a change needs a margin of at least 0.005 m; smaller
# differences are ties and go to the simpler or cheaper value (off, fewer windows).
# Sampler-only options (sample_temperature) are judged on best-of-20 ADE (clustered), with
# the raw best-of-20 ADE as the tie-break.  Winners are confirmed together on validation
# (a pass 2 entry, added after pass 1) before the benchmark scores the choice once on test.
splits:
  thor_magni: []
  eth_ucy: [eth, hotel, univ, zara1, zara2]

subsets:
  seed_scale: null
  benchmark: null
  tune: {train: 1000, val: 300, score_on: val}
  tune_4000: {train: 4000, val: 300, score_on: val}

subset_variants:
  benchmark: null
  tune: [original, extended, ext_mirror, ext_cv_prior_05, ext_cv_prior_2, ext_temp_07, ext_stemp_13]
  # pass 1: extended only; pass 2 adds the sampler temperatures at the chosen training size
  tune_4000: [extended, ext_stemp_15, ext_stemp_20]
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
  # Round 1's choice (config/config.yaml's extended at the commit that added this file).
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
  no_hidden_layer: null
  no_state_dim: null
  no_discount: null
  leaky_relu: null
  mse_loss: null
  # Pass 1: one option each.
  ext_mirror: {<<: *extended, mirror: true}              # left-right mirrored training windows
  ext_cv_prior_05: {<<: *extended, cv_prior: 0.5}        # constant-velocity move prior, initial weight 0.5
  ext_cv_prior_2: {<<: *extended, cv_prior: 2.0}         # ... initial weight 2
  ext_temp_07: {<<: *extended, temperature: 0.7}         # sharper policy for the deterministic forecast
  ext_stemp_13: {<<: *extended, sample_temperature: 1.3} # wider policy for the sampled forecasts
  # Pass 2 (added after pass 1): pass 1 chose 4000 training windows (-0.009 m) and tied
  # everything else; the sampler's temperature is tried further at the chosen size.
  ext_stemp_15: {<<: *extended, sample_temperature: 1.5}
  ext_stemp_20: {<<: *extended, sample_temperature: 2.0}

stats:
  references: [original, cv, extended]

report:
  benchmark_subset: tune
  headline_subset: tune
  scene_figure_split: null
