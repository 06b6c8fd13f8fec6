# How predicted segments are compared with the reference segments (evaluation.matching), and the
# chance level every score is reported beside (evaluation.controls).
# Reference segments shorter than this many frames are dropped (the paper drops 1-2-frame ones).
min_reference_length: 3
# The tolerance tau in frames. The paper allows "an average of 3-4 frames".
tolerance: 4
# Which reading of "similar" gives the headline similarity (every reading is reported beside it):
# both_ends: |start diff| <= tau and |end diff| <= tau;
# averaged: (|start diff| + |end diff|) / 2 <= tau;
# start_points: reference start points matched one-to-one to predicted ones within tau.
reading: both_ends
# How candidates are counted (orthogonal to the reading; any rule goes with any reading).
# optimal: maximum one-to-one matching (smallest total offset among maximum matchings).
# greedy_reference | greedy_nearest | many_to_one | ruptures: the looser rules, for comparison.
rule: optimal
# Rules and readings of the similarity-against-tau curve (null = the rule above; every reading).
curve_rules: null
curve_readings: null
# Tolerances reported in the similarity-against-tau curve.
tolerances: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
# Margin (frames) of the boundary precision / recall / F1; null = same as tolerance.
boundary_margin: null
# Chance-level controls of every evaluated row, from the segmentation's own number of segments K:
# uniform (K equal segments) and random (K - 1 boundaries drawn uniformly without replacement).
chance:
  # Random draws R (at least). 1000 keeps the standard error of the random mean near 0.1 points
  # on TUM Kitchen; the record holds it (random_*_se) and the draws used (chance_draws).
  draws: 1000
  # Where some metric's standard error at `tolerance` is not below this (a fraction: 0.5 points),
  # more draws are taken, up to 10001 (enough for any metric in [0, 1]). null: exactly `draws`.
  max_standard_error: 0.005
  # Central interval of the random draws reported beside the mean.
  level: 0.95
  # Seed of the draws (with N and K): the top-level seed.
  seed: ${seed}
