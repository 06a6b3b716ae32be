# JSON schema (draft 2020-12, YAML syntax) of one dataset entry under `datasets:`.
# Mirrors medirl.data.config.DatasetConfig, whose from_dict gives the precise errors
# (it also checks that every part pattern names a listed file and that split parts
# and test scenes exist).
$schema: "https://json-schema.org/draft/2020-12/schema"
title: dataset entry
type: object
additionalProperties: false
required: [root, files, scenes, parts, format, splits]
properties:
  name: {type: string, minLength: 1}
  description: {type: string}
  root:
    type: string
    minLength: 1
    description: folder of the dataset inside the data dir and the mirror
  files:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [path, url, sha256]
      properties:
        path: {type: string, minLength: 1, description: path relative to root}
        url: {type: string, minLength: 1, description: public download URL pinned to a commit}
        sha256: {type: string, pattern: "^[0-9a-fA-F]{64}$"}
  scenes:
    type: array
    minItems: 1
    items: {type: string, minLength: 1}
  scene_context:
    type: object
    description: walkable-area maps of the scenes (medirl.data.config.SceneContextConfig)
    additionalProperties: false
    required: [root, files, maps, scene_of]
    properties:
      root: {type: string, minLength: 1, description: folder of the scene files in the data dir and the mirror}
      files: {$ref: "#/properties/files"}
      maps:
        type: object
        minProperties: 1
        additionalProperties:
          type: object
          additionalProperties: false
          required: [mask, homography, pixel_order]
          properties:
            mask: {type: string, minLength: 1}
            homography: {type: string, minLength: 1}
            pixel_order: {enum: [row_col, col_row]}
            reference: {type: string, minLength: 1}
      scene_of:
        type: object
        description: scene -> map name, or null for a scene without a map
        additionalProperties: {type: [string, "null"]}
  parts:
    type: object
    minProperties: 1
    description: part name -> file pattern relative to root; {scene} is replaced by each scene
    additionalProperties: {type: string, minLength: 1}
  format:
    type: object
    additionalProperties: false
    required: [columns, native_dt]
    properties:
      delimiter: {type: string, minLength: 1, description: "field separator; 'whitespace' = runs of blanks"}
      header: {type: boolean}
      columns:
        type: object
        additionalProperties: false
        required: [id, x, y]
        oneOf:
          - required: [time]
            not: {required: [frame]}
          - required: [frame]
            not: {required: [time]}
        properties:
          time: {$ref: "#/$defs/column"}
          frame: {$ref: "#/$defs/column"}
          id: {$ref: "#/$defs/column"}
          x: {$ref: "#/$defs/column"}
          y: {$ref: "#/$defs/column"}
          z: {$ref: "#/$defs/column"}
          agent: {$ref: "#/$defs/column"}
      unit: {enum: [m, cm, mm, px]}
      pixel_scale: {type: number, exclusiveMinimum: 0, description: metres per pixel (unit px)}
      frame_dt: {type: number, exclusiveMinimum: 0, description: seconds per frame number (columns.frame)}
      native_dt: {type: number, exclusiveMinimum: 0}
      target_dt: {type: number, exclusiveMinimum: 0}
      max_gap: {type: number, exclusiveMinimum: 0}
      max_speed: {type: number, exclusiveMinimum: 0}
  windowing: {enum: [sliding, tracklet]}
  min_peds: {type: integer, minimum: 0}
  neighbours: {enum: [same_time, thor_recordings]}
  splits:
    type: object
    minProperties: 1
    additionalProperties:
      oneOf:
        - type: object
          additionalProperties: false
          required: [kind, test_scenes]
          # validation from val_part (default val), or carved from train_part by track
          not: {anyOf: [{required: [val_part, val_fraction]}, {required: [val_scenes, val_fraction]}]}
          dependentRequired: {val_fraction: [val_seed], val_seed: [val_fraction]}
          properties:
            kind: {const: leave_out}
            test_scenes: {type: array, minItems: 1, items: {type: string}}
            test_part: {type: string}
            train_part: {type: string}
            val_part: {type: string}
            val_fraction:
              type: number
              exclusiveMinimum: 0
              exclusiveMaximum: 1
              description: fraction of the training part's tracks carved off for validation (instead of val_part)
            val_seed: {type: integer, minimum: 0, description: seed of the val_fraction draw}
            val_scenes:
              type: array
              uniqueItems: true
              items: {type: string}
              description: >-
                leave-one-scene-out validation: scenes held out of training whose val_part alone validates
        - type: object
          additionalProperties: false
          required: [kind, seed]
          properties:
            kind: {const: random}
            part: {type: string}
            test_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            val_fraction: {type: number, minimum: 0, exclusiveMaximum: 1}
            seed: {type: integer, minimum: 0}
$defs:
  column:
    oneOf:
      - {type: string, minLength: 1}
      - {type: integer, minimum: 0}
