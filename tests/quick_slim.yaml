# The quick study's one ETH/UCY cell: zara1, subset tiny, the six variants that apply
# there and the four baselines. For the tests that run a study a second time
# (through SLURM, tests/test_slurm.py; killed and resumed, tests/test_resume.py) and
# compare it with the quick study: every job of this study is one of the quick study's,
# with the same settings, so its per-window errors and metrics.csv rows must equal the
# quick study's rows of the same keys. Over config/quick.yaml:
#   snakemake --cores 2 --configfile config/quick.yaml tests/quick_slim.yaml
splits:
  thor_magni: []
  eth_ucy: [zara1]

subsets:
  tiny_all: null
  tiny_val: null

subset_variants:
  tiny_all: null
  tiny_val: null

ablations:            # the extension's ablation of config/quick.yaml is left out
  extended_no_blend: null
  extended_no_mirror: null
  extended_no_scene: null
  extended_king_moves: null
  extended_dense: null
  extended_no_clustering: null

report:
  benchmark_subset: tiny
  headline_subset: tiny
