# medirl default study: `snakemake --cores 2` runs it and writes results/report.html.
#
# Fan-out: dataset split x ablation variant x seed x data subset.  The dataset
# definitions (files, checksums, columns, splits) are in config/datasets.yaml,
# loaded first; this file, then any `--configfile` overlay (config/quick.yaml,
# config/full.yaml), are deep-merged on top.  Every key is checked against
# workflow/schemas/config.schema.yaml: a typo is an error naming the key.

# Where the published data files are fetched to, and a local copy to take them
# from instead of downloading (null: env MEDIRL_DATA_MIRROR, else the public
# URLs in config/datasets.yaml).  Checksums are verified either way.
data_dir: data
data_mirror: null

# Torch device for training and forecasting: auto (cuda when available), cpu, cuda, cuda:N.
device: auto

# Splits of each dataset that the study runs (an empty list leaves a dataset out).
splits:
  thor_magni: [scenario5]                      # has the height z: all six variants run
  eth_ucy: [eth, hotel, univ, zara1, zara2]    # no z: 2-D state; no_state_dim is "not applicable"

# Named data subsets, drawn reproducibly from the run seed (null count = every window).
subsets:
  seed_scale: {train: 100, val: 40, test: 40}    # the replication's size (the built-in subset seed_scale)
  # The benchmark table's subset: 2000 training windows and EVERY test window of each split
  # (33 654 on ETH/UCY), for extended and the baselines (subset_variants).
  # config/benchmark.yaml trains on 4000 windows, with original beside extended.
  benchmark: {train: 2000, val: 500, test: null}

# Subset -> the variants run on it (a subset not listed runs every variant; the
# baselines run in every cell).  The ablation grid is the seed_scale subset, original
# included; the default study's benchmark sample runs the extension beside the baselines
# (config/benchmark.yaml runs original there too).
subset_variants:
  benchmark: [extended, extended_king_moves]   # extended_king_moves: a network extended chooses from

# Which model runs keep their checkpoint (model.pt, 46 MB at paper width), as a
# product of lists: a run is kept when its variant, seed and subset are each
# listed (a list left out = any; `keep_models: null` keeps none).  The others
# keep what the tables read: per-window errors, losses.csv and model.json.  A kept
# model is re-forecast with `python -m medirl forecast` (docs/operations.md).
keep_models:
  variants: [original, extended]
  seeds: [0]
  subsets: [benchmark]

seeds: [0, 1, 2]

# Subset -> its own seeds (a subset not listed runs every seed above).  The ablation
# grid (seed_scale) runs three seeds, the benchmark sample one; config/benchmark.yaml runs
# the full benchmark on all three.
subset_seeds:
  benchmark: [0]

# The base ("original") variant: the paper's network and objective.  Flat keys,
# each routed by medirl.variant.resolve_variant to the config that owns it
# (config/README.md lists every key); keys not given take the code defaults.
base:
  state_dims: [x, y, z]        # the state includes the pedestrian's height z
  hidden_sizes: [4096, 2048]   # two hidden layers, as in Fahad et al. 2018
  activation: relu
  loss: maxent                 # MaxEnt deep IRL: gradient mu_D - E[mu]
  learning_rate: 0.001         # Adam, as in the paper
  batch_size: 32
  epochs: 50                   # the paper's 50, with early stopping on the validation loss
  patience: 3                  # epochs without a lower validation loss before stopping
  n_samples: 20                # sampled forecasts for best-of-20
  # One best-of-K sampler for every variant and the cv_sampled baseline (medirl.sampling):
  # 1000 draws per window, reduced to the deterministic forecast + 19 K-means representatives.
  oversample: 1000
  reduction: kmeans
  kde_samples: 2000            # draws per window of the KDE-NLL (not reduced; the first 1000 are the ones reduced)
  gamma: 0.9                   # discount of soft value iteration (no_discount sets 1.0)

# Ablations: name -> overrides of base.  Exactly these variants run.  Adding an
# entry adds only its jobs; the finished ones stay valid.
ablations:
  original: {}
  no_hidden_layer: {hidden_sizes: [4096]}      # (1) remove the 2048 layer, keep 4096
  no_state_dim: {state_dims: [x, y]}           # (2) drop the height z (3-D -> 2-D state)
  no_discount: {gamma: 1.0}                    # (3) no discounting in soft value iteration
  leaky_relu: {activation: leaky_relu}         # (4) Leaky ReLU instead of ReLU
  mse_loss: {loss: mse}                        # (5) mean-squared error instead of MaxEnt
  # This project's extension (not the paper's model; reported beside it): a lattice with
  # several step lengths (half-step cells, moves of up to 1.5 x the observed step, so
  # speeding up, slowing down and stopping are moves), a learned reward per move, the
  # scene's walkable area and the speed history as features, a per-cell reward net
  # (shared weights: less overfitting than the dense net), the exact path likelihood
  # (gamma 1), and as deterministic forecast the point of least expected distance to the
  # pedestrian at each step under the policy (geometric median of its rollouts).
  # The deterministic forecast is then mixed with constant velocity at a weight each run
  # fits on its own validation windows after training (cv_blend: fit; forecast only, the
  # samples stay the policy's; the rule: docs/tuning.md, "The fitted blend weight").
  # Training also sees each window's left-right mirror image (mirror: true).
  # Each run also forecasts its validation windows with the network extended_king_moves trained in the
  # same cell and seed, and takes that deterministic forecast where it is at least 0.005 m lower in ADE
  # there (deterministic_from; the samples stay extended's own; medirl.choice).
  # How each setting was chosen, on validation windows only: docs/tuning.md.
  extended:
    cell_scale: 0.5
    forward_moves: 3
    side_moves: 2
    cells_forward: 30      # 15 observed steps ahead (1.25 x constant velocity's reach)
    cells_side: 7
    min_cell_size: 0.01    # smallest cell edge (m): a standing pedestrian's lattice shrinks with its step
    architecture: cellwise
    hidden_sizes: [32, 16]
    action_reward: true
    channels: [coords, sam, motion, history, scene]
    gamma: 1.0
    timing: median         # per-step geometric median of the rollouts
    cv_blend: fit          # (1 - w) x that median + w x constant velocity per step, w fitted per run on validation
    learning_rate: 0.001
    epochs: 10
    early_stopping: false  # exactly `epochs` epochs, the last weights kept
    mirror: true           # train on each window and its left-right mirror image
    deterministic_from: [extended_king_moves]   # the deterministic forecast's network, chosen per run on validation
  # The extension's ablation: each entry is the entry it extends with one part removed (the report's
  # "What the extension's parts do" pairs each with that entry on the same windows and seeds).
  # Entries that change only forecast settings (no_blend, no_clustering, no_choice) extend extended and
  # forecast with its trained networks. The entries that train another network (no_mirror, no_scene,
  # king_moves) extend extended_no_choice: their deterministic forecast is their own network's, so the
  # pair differs in that one part (the choice's other network has every part but the lattice).
  # extended_no_scene does not run on THOR-MAGNI, which has no scene maps. The king-move lattice
  # spans extended's: 15 observed steps ahead, 4 to each side, 1 back. One more part, the paper's
  # dense network (extended_dense, 20 M weights), runs in config/benchmark.yaml and config/quick.yaml.
  extended_no_blend: {extends: extended, cv_blend: 0.0, label: "Extended without the CV blend"}
  extended_no_choice: {extends: extended, deterministic_from: [], label: "Extended with its own network's deterministic forecast"}
  extended_no_clustering: {extends: extended, reduction: none, label: "Extended without K-means of its draws"}
  extended_no_mirror: {extends: extended_no_choice, mirror: false, label: "Extended without mirror augmentation"}
  extended_no_scene: {extends: extended_no_choice, channels: [coords, sam, motion, history],
                      label: "Extended without the scene channels"}
  extended_king_moves: {extends: extended_no_choice, cell_scale: 1.0, forward_moves: 1, side_moves: 1, cells_forward: 15,
                        cells_side: 4, cells_back: 1, label: "Extended on the paper's king-move lattice"}

# Baselines: name -> {kind, parameters}, scored in every cell on the models' test windows
# (medirl.baselines.BASELINE_KINDS).  Adding an entry plans only its jobs (one per cell);
# an overlay removes one by setting it to null.  `cv` is the anchor every method is compared
# with.  The stochastic kinds share the variants' sampler (base: n_samples, oversample,
# reduction, kde_samples), except that cvm_s keeps its K = 20 raw draws, as Schöller et al. define it.
baselines:
  cv: {kind: cv}                         # constant velocity
  linear: {kind: linear}                 # least-squares line through the 8 observed points
  cv_sampled: {kind: cv_sampled}         # CV with heading + log-normal speed noise fitted on the training windows
  cvm_s: {kind: cvm_s, heading_sd_deg: 25}   # CVM-S: last displacement rotated by N(0, 25 deg) per draw

# Statistics of results/tables/summary.csv (medirl.study.StatsConfig; defaults when empty).
stats: {}

# The HTML report (medirl.report.ReportConfig; defaults when empty): e.g.
# headline_subset (the subset drawn in the figures), dpi.
report:
  # The ETH/UCY benchmark table on every test window (subset benchmark); the
  # figures and the ablation tables on the seed_scale grid, where every variant ran.
  benchmark_subset: benchmark
  headline_subset: seed_scale
  # Forecasts over the scene and a reward map (medirl.report.scene_figures): a few zara1
  # test windows of the model keep_models keeps there (extended, seed 0, benchmark).
  scene_figure_split: zara1
  scene_figure_variant: extended
