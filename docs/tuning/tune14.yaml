# Round 14: settings of `extended` no round had judged (the MDP's discount, the learned move
# rewards, the lattice's longest forward and sideways moves), on held-out scenes.
# Over config/tune.yaml and docs/tuning/heldout_conditions.yaml (seed 0, 4000 training windows of
# each `<split>_loso` split, scored on the validation windows of the scene held out of its training;
# no test window is drawn, forecast or scored), run in that diagnosis round's folder, whose
# `extended`, cv and cv_sampled jobs it reuses:
#
#   snakemake --cores 2 --configfile config/tune.yaml docs/tuning/heldout_conditions.yaml \
#     docs/tuning/tune14.yaml --rerun-triggers mtime params input
#
# The rule (config/tune.yaml's, rounds 9-12), written before the run: a candidate passes if it
# lowers the 5-split mean validation ADE of the deterministic forecast or of the clustered
# best-of-20 by at least 0.005 m without raising the other by 0.005 m or more; smaller differences
# are ties, and a tie goes to the current or the cheaper value. Candidates that pass are added one
# at a time in the order of their gains, each judged against the step before it; the first that
# fails ends the round.
subset_variants:
  validation: [extended, extended_gamma_09, extended_no_action_reward, extended_forward_4, extended_side_3]
ablations:
  extended_gamma_09: {extends: extended, gamma: 0.9}                 # the paper's discount
  extended_no_action_reward: {extends: extended, action_reward: false}  # rewards per cell only
  extended_forward_4: {extends: extended, forward_moves: 4}           # up to 2 x the observed step
  extended_side_3: {extends: extended, side_moves: 3}                 # wider sideways moves
