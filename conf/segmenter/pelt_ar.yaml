# PELT with the ClaSP authors' TSSB settings: ruptures.Pelt with the ar cost, pen 10, jump 5, a
# minimum segment of 5 window sizes or min_size frames. The harness's `pelt` keeps its own rule
# (l2, BIC penalty). See pipeline/segmenters/binseg.py.
_target_: pipeline.segmenters.binseg.PeltArSegmenter
model: ar
pen: 10.0
# PELT's penalty decides the number of change points: only null.
n_segments: null
# A window size in frames; null here. pelt_tssb reads TSSB's hint.
window_size: null
min_size_windows: 5
min_size: 5
jump: 5
signal: first_pc
# How the ar cost is computed: lstsq (ruptures' CostAR, a least-squares solve per segment) or
# gram (the same cost from prefix sums, O(1) in the segment's length; pipeline/segmenters/binseg.py).
ar_solver: lstsq
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "TCPDBench (van den Burg & Williams 2020, abed_conf.py): manual penalties numpy.logspace(-3, 3, 101), with ruptures' ar and l2 costs"
  grid:
    model: [ar, l2]
    pen: {logspace: [-3, 3, 101]}
