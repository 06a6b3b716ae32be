# The quick study's one ETH/UCY cell: zara1, subset tiny, every variant that applies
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

report:
  benchmark_subset: tiny
  headline_subset: tiny
