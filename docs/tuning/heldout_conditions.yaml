# Diagnosis round: where does `extended` lose to constant velocity on scenes it never trained on?
# Over config/tune.yaml (seed 0, 4000 training windows of each `<split>_loso` split, scored on the
# validation windows of the scene held out of its training: 1684 windows over the five splits; no
# test window is drawn, forecast or scored):
#
#   git clone . ../heldout && cd ../heldout && \
#     snakemake --cores 2 --configfile config/tune.yaml docs/tuning/heldout_conditions.yaml
#
# Read from results/report/conditions.csv (python -m medirl.report.markdown): each method's ADE by
# the window's observed speed, crowd density and speed change (medirl.conditions), pooled over the
# five held-out scenes. `extended` forecasts with tune.yaml's fixed cv_blend: 0.5.
#
# The rule, written before the run:
#   1. If `extended`'s ADE on the windows observed below 0.5 m/s is above CV's by 0.005 m or more,
#      held-out scenes show a loss that the in-scene validation windows of the blend rounds did not,
#      and a blend weight per observed-speed bin is a candidate: judged by the rule of the blend
#      rounds (docs/tuning/blend_by_window.py: cross-fitted, built only if it lowers the five
#      splits' mean ADE over all windows and over the decelerating ones), on these held-out
#      windows with the kept models.
#   2. Otherwise nothing changes: no validation window drawn from the training pool shows it.
subset_variants:
  validation: [extended]
ablations:
  extended_candidate: null
keep_models:
  variants: [extended]
  seeds: [0]
  subsets: [validation]
