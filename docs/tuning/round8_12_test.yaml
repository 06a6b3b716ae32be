# Rounds 8 to 12's candidates scored ONCE on the test windows, after round 12's choice was
# applied (config/config.yaml's extended: mirror + 1000 rollouts, README "Rounds 8 to 12").
# These numbers choose nothing; issue 16 asks, for a target out of reach, for the validation
# and the test numbers of each thing tried.
#
#   snakemake --cores 2 --configfile config/round8_12_test.yaml
#
# Seed 0, subset record_2000: config/benchmark.yaml's 4000 training windows, but 2000 test
# windows per split drawn from the seed (every window of eth's 181 and hotel's 1053; a fifth of
# the test windows in all), THÖR-MAGNI included (never tuned on): the comparisons are paired,
# each candidate against extended on the same windows (every test window of seven variants
# would take about two hours on 2 cores; its first seven variants took 56 min).
# The candidates that train a net of their own, as their round ran them: round 8's mirror,
# cv_prior and ensemble + goal, round 10's two cell floors, round 11's floor with 1000
# rollouts, round 12's two steps (ext_mirror and ext_min_cell_010_oversample_1000 were added
# after the first run: README, "Rounds 8 to 12's candidates on test"). Round 9's 1000 and 2000
# rollouts differ from extended only in the sampler: they are scored from the same network,
# kept by config/round3_6_test.yaml, with `python -m medirl forecast --set oversample=...`.
# extended is restated as the rounds judged it (config/config.yaml's at the commit that added
# config/tune8.yaml: no mirror, 200 rollouts), and the round-12 choice too
# (ext_mirror_oversample_1000: config/config.yaml's extended today, on these windows).
subsets:
  seed_scale: null
  benchmark: null
  record_2000: {train: 4000, val: 500, test: 2000}

subset_variants:
  benchmark: null
  record_2000: [extended, ext_mirror, ext_cv_prior_05, ext_ensemble_goal, ext_min_cell_010, ext_min_cell_016,
                ext_min_cell_010_oversample_1000, ext_mirror_oversample_1000, ext_mirror_oversample_1000_min_cell_010]
subset_seeds:
  benchmark: null
  record_2000: [0]
seeds: [0]
keep_models: null

baselines:
  linear: null
  cvm_s: null

# The sampler the round ran with (config/config.yaml's base has 1000 draws since round 12).
base:
  oversample: 200

ablations:
  # The rounds' extended (config/config.yaml's when round 8 began), anchored for the candidates.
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
  # Round 8
  ext_mirror: {<<: *extended, mirror: true}
  ext_cv_prior_05: {<<: *extended, cv_prior: 0.5}
  ext_ensemble_goal: {<<: *extended, ensemble_size: 3, goal_reward: true}
  # Round 10
  ext_min_cell_010: {<<: *extended, min_cell_size: 0.1}
  ext_min_cell_016: {<<: *extended, min_cell_size: 0.16}
  # Round 11
  ext_min_cell_010_oversample_1000: {<<: *extended, min_cell_size: 0.1, oversample: 1000}
  # Round 12 (its first step, kept, is config/config.yaml's extended today)
  ext_mirror_oversample_1000: {<<: *extended, mirror: true, oversample: 1000}
  ext_mirror_oversample_1000_min_cell_010: {<<: *extended, mirror: true, oversample: 1000, min_cell_size: 0.1}

stats:
  references: [cv, extended]

report:
  benchmark_subset: record_2000
  headline_subset: record_2000
  scene_figure_split: null
