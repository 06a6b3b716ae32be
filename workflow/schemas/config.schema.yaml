$schema: "https://json-schema.org/draft/2020-12/schema"
title: medirl study config
description: >
  The whole study: which data, which subsets and seeds, the base variant and its
  ablations. Validated when the workflow is parsed; additionalProperties is false
  at every level, so an unknown key or a typo is an error that names it.
  Values of the flat variant settings are checked again (ranges, combinations)
  by medirl.variant.resolve_variant.
type: object
additionalProperties: false
required: [datasets, splits, subsets, seeds, base, ablations]
properties:
  data_dir:
    description: Folder the published data files are fetched into and read from.
    type: string
    minLength: 1
    default: data
  data_mirror:
    description: >
      Local folder with a copy of the published files (same layout as data_dir);
      null = environment variable MEDIRL_DATA_MIRROR, else download from the
      public sources. Checksums are verified either way.
    type: [string, "null"]
    default: null
  device:
    description: Torch device for training and forecasting (auto = cuda when available, else cpu).
    type: string
    pattern: "^(auto|cpu|cuda(:[0-9]+)?)$"
    default: auto
  datasets:
    description: Dataset definitions (config/datasets.yaml), by name.
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "dataset.schema.yaml"}
  splits:
    description: Which of each dataset's splits the study runs; an empty list leaves the dataset out.
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: array
      uniqueItems: true
      items: {$ref: "#/$defs/name"}
  subsets:
    description: >
      Named data subsets: window counts of the train/val/test draws (a count of
      null takes every window) or a built-in name. An overlay removes an
      inherited subset by setting it to null.
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/subset"}
  subset_variants:
    description: >
      Subset name -> the variants (ablations entries) run on it; a subset not listed
      runs every variant, and the baselines run in every cell. An overlay removes an
      inherited entry by setting it to null. Names are checked against subsets and
      ablations when the grid is built (medirl.study.Study).
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: array
      minItems: 1
      uniqueItems: true
      items: {$ref: "#/$defs/name"}
  subset_seeds:
    description: >
      Subset name -> the seeds its cells run (a subset not listed runs every seed of
      `seeds`). The default study runs its full-test-set benchmark subset on one seed
      and the ablation grid on three (config/benchmark.yaml: three on the benchmark).
      An overlay removes an inherited entry by setting it to null.
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: array
      minItems: 1
      uniqueItems: true
      items: {$ref: "#/$defs/seed"}
  keep_models:
    description: >
      Which model runs keep their checkpoint model.pt (medirl.study.KeepModels): a run
      is kept when its variant, seed and subset are each listed; a list left out
      matches any; null keeps none. Every run keeps its per-window errors, losses.csv
      and model.json. The runs whose network an entry that changes only forecast
      settings forecasts with keep model.pt too (docs/operations.md).
    type: [object, "null"]
    default: null
    additionalProperties: false
    properties:
      variants: {type: array, uniqueItems: true, items: {$ref: "#/$defs/name"}, description: Variants kept.}
      seeds: {type: array, uniqueItems: true, items: {$ref: "#/$defs/seed"}, description: Seeds kept.}
      subsets: {type: array, uniqueItems: true, items: {$ref: "#/$defs/name"}, description: Subsets kept.}
  seeds:
    description: Run seeds (data subset draw, network initialisation, sampling).
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/seed"}
  base:
    description: Settings of the base ("original") variant.
    $ref: "#/$defs/settings"
  ablations:
    description: >
      Variant name -> overrides of base. Exactly these variants run; {} is the base
      itself. An overlay removes an inherited entry by setting it to null. A baseline's
      name (medirl.study.BASELINES) is rejected when the grid is built.
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      allOf:
        - {$ref: "#/$defs/settings"}
        - properties:
            label: {type: string, minLength: 1, maxLength: 80, description: "The variant's display name in the report (default: its paper wording, else its name)."}
            extends: {$ref: "#/$defs/name", description: "Another ablations entry whose settings this one starts from (its own keys on top); the report compares it with that entry."}
  baselines:
    description: >
      Baseline name -> {kind, parameters} (medirl.baselines.BaselineSpec), scored in every
      cell; cv (kind cv) is the anchor. An overlay removes an inherited entry by setting it to null.
    type: object
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [kind]
      properties:
        kind:
          enum: [cv, linear, cv_sampled, cvm_s]
          description: "cv: constant velocity; linear: least-squares line; cv_sampled: CV with fitted heading and speed noise; cvm_s: Schöller et al. 2020."
        heading_sd_deg: {type: number, exclusiveMinimum: 0, description: "cvm_s only: SD (degrees) of the heading rotation per draw."}
      if: {not: {properties: {kind: {const: cvm_s}}}}
      then: {not: {required: [heading_sd_deg]}}
  stats:
    description: Statistics of summary.csv (medirl.study.StatsConfig).
    type: object
    additionalProperties: false
    default: {}
    properties:
      n_boot: {type: integer, minimum: 100, description: Hierarchical bootstrap replicates per block.}
      n_perm: {type: integer, minimum: 0, description: Sign-flip permutations per block.}
      ci_level: {type: number, exclusiveMinimum: 0.5, exclusiveMaximum: 1, description: Coverage of every confidence interval.}
      rng_seed: {type: integer, minimum: 0, description: Seed of the bootstrap/permutation generator.}
      references:
        description: Methods every other method is compared with (paired).
        type: array
        uniqueItems: true
        items: {$ref: "#/$defs/name"}
  report:
    description: Settings of the HTML report (medirl.report.ReportConfig).
    type: object
    additionalProperties: false
    default: {}
    properties:
      headline_subset:
        description: Subset drawn in the figures (null = the subset with the most test windows; ties, config order).
        type: [string, "null"]
      benchmark_subset: {type: string, description: Subset of the ETH/UCY benchmark table.}
      benchmark_dataset: {type: string, description: Dataset name of the ETH/UCY benchmark.}
      dpi: {type: integer, minimum: 30, maximum: 300, description: Resolution of the PNG figures.}
      scene_figure_split:
        description: >
          Split whose test windows the scene figures draw over the scene's reference frame, from
          the model kept there (keep_models); null = no scene figures.
        type: [string, "null"]
      scene_figure_variant:
        description: Variant of the kept model the scene figures draw (null = the reference variant).
        type: [string, "null"]
      scene_figure_windows: {type: integer, minimum: 1, maximum: 12, description: Test windows drawn over the scene.}
$defs:
  seed:
    description: A run seed; at most 2**32 - 1, so that every generator a run seeds takes it as it is.
    type: integer
    minimum: 0
    maximum: 4294967295
  name:
    description: A name used in file paths and wildcards (medirl.study.NAME_PATTERN, at most 64 characters).
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_]{0,63}$"
  subset:
    oneOf:
      - description: A built-in subset of medirl.data.subsets (seed_scale = 100/40/40, full = all).
        enum: [seed_scale, full]
      - type: object
        additionalProperties: false
        properties:
          train:
            description: Training windows drawn (null or absent = all).
            type: [integer, "null"]
            minimum: 1
          val:
            description: Validation windows drawn (null or absent = all).
            type: [integer, "null"]
            minimum: 1
          test:
            description: Test windows drawn (null or absent = all); leave out when score_on is val.
            type: [integer, "null"]
            minimum: 1
          score_on:
            description: >
              Windows every method of the subset (variants and baselines) is forecast and
              scored on: test (the split's test windows, for the tables) or val (the drawn
              validation windows of the training scenes, for choosing settings: no test
              window is drawn, forecast or scored; config/tune.yaml); absent = test. A val-scored subset
              needs val >= 1 (or null = every validation window).
            enum: [test, val]
  settings:
    description: >
      The flat variant keys (config/README.md), each routed to the config that owns it;
      `label` and `extends` are allowed in an ablations entry only.
    type: object
    additionalProperties: false
    properties:
      label: {type: string, description: "An ablations entry's display name in the report (not a setting; refused in base)."}
      extends: {type: string, description: "The ablations entry an entry starts from (not a setting; refused in base)."}
      cells_forward: {type: integer, minimum: 1, description: Lattice cells ahead of the pedestrian.}
      cells_back: {type: integer, minimum: 0, description: Lattice cells behind the pedestrian.}
      cells_side: {type: integer, minimum: 0, description: Lattice cells to each side.}
      min_cell_size: {type: number, exclusiveMinimum: 0, description: Smallest lattice cell (m).}
      cell_scale: {type: number, exclusiveMinimum: 0, description: Cell edge in units of the last observed step.}
      forward_moves: {type: integer, minimum: 1, description: Longest forward move per step (cells).}
      side_moves: {type: integer, minimum: 1, description: Longest sideways move per step (cells).}
      state_dims:
        description: State coordinates in the coords channel ([x, y, z] or [x, y]; z = height).
        type: array
        uniqueItems: true
        items: {enum: [x, y, z]}
        allOf:
          - {contains: {const: x}}
          - {contains: {const: y}}
      channels:
        description: Feature channel groups.
        type: array
        uniqueItems: true
        minItems: 1
        items: {enum: [coords, sam, motion, history, scene]}
      sam_sectors: {type: integer, minimum: 1, description: Social Affinity Map angular sectors.}
      sam_ring_edges:
        description: Outer radii (m) of the Social Affinity Map rings, increasing; the first ring starts at 0.
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
      architecture: {enum: [dense, cellwise], description: "Reward network: dense (the paper's) or cellwise."}
      hidden_sizes:
        description: Hidden layer widths, input side first; empty = linear reward.
        type: array
        items: {type: integer, minimum: 1}
      activation: {enum: [relu, leaky_relu], description: Hidden layer activation.}
      dense_pool: {type: integer, minimum: 1, description: "Dense input only: block edge (cells) over which per-state features are averaged."}
      action_reward: {type: boolean, description: Also learn a per-window reward for each move.}
      loss: {enum: [maxent, mse], description: Training objective.}
      gamma: {type: number, exclusiveMinimum: 0, maximum: 1, description: Discount factor of soft value iteration.}
      learning_rate: {type: number, exclusiveMinimum: 0, description: Adam learning rate.}
      weight_decay: {type: number, minimum: 0, description: L2 penalty (the log P(theta) prior).}
      batch_size: {type: integer, minimum: 1, description: Windows per optimiser step.}
      epochs: {type: integer, minimum: 1, description: Maximum training epochs.}
      patience: {type: integer, minimum: 1, description: Stop after this many epochs without a lower validation loss (with early_stopping).}
      early_stopping: {type: boolean, description: "true: stop on the validation loss and keep the best weights; false: train exactly epochs epochs and keep the last weights."}
      mirror: {type: boolean, description: "Also train on the left-right mirror images of the training windows (agent frame; features and demonstrations flipped together)."}
      n_samples: {type: integer, minimum: 1, description: Sampled forecasts for best-of-K metrics.}
      timing: {enum: [expected_moves, median], description: Timing of the deterministic forecast.}
      oversample: {type: integer, minimum: 1, description: "Draws per window before the reduction to n_samples; at least n_samples (checked when the grid is built)."}
      reduction: {enum: [none, kmeans], description: How the draws become the n_samples forecasts.}
      kde_samples: {type: integer, minimum: 3, description: "Draws per window of the KDE-NLL (not reduced; medirl.kde)."}
      cv_blend:
        description: "Weight w of constant velocity in the deterministic forecast, (1 - w) policy forecast + w CV per step (0 = the policy alone; forecast only); fit = each run fits w on its own validation windows (medirl.blend)."
        anyOf:
          - {type: number, minimum: 0, maximum: 1}
          - {const: fit}
      deterministic_from:
        description: "Other ablations entries whose networks (trained in the same cell with the same seed) may give the deterministic forecast: each run takes the one of lowest validation ADE if it is at least 0.005 m below its own network's (medirl.choice); the sampled forecasts stay its own. [] = its own network's, always."
        type: array
        items: {type: string}
