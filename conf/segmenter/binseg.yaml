# Binary segmentation, ruptures.Binseg, with the ClaSP authors' TSSB settings (ar cost, pen 10,
# jump 5, minimum segment 5 window sizes or min_size frames). See pipeline/segmenters/binseg.py.
_target_: pipeline.segmenters.binseg.BinsegSegmenter
# ruptures' cost: ar (autoregressive, order 4, one signal), l2, l1, rbf, normal, linear, rank, mahalanobis.
model: ar
# Penalty per change point (the authors' 10), when n_segments is null.
pen: 10.0
# null: the penalty decides; "reference": as many as the reference (an oracle); or an int.
n_segments: null
# A window size in frames; null here (motion data have none). binseg_tssb reads TSSB's hint.
window_size: null
# Minimum segment length in window sizes, when window_size is given (the authors' 5).
min_size_windows: 5
# Minimum segment length in frames when window_size is null (ruptures' ar cost needs 5).
min_size: 5
# Candidate change points every jump frames (ruptures' default 5, which the authors kept).
jump: 5
# With several columns (motion data): first_pc (the first principal component of the
# standardised columns) or all (for a multivariate model). One column is used as it is.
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
