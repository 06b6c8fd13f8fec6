# ClaSP as its authors ship it: claspy 0.2.8's BinaryClaSPSegmentation with claspy's defaults
# (window size and number of segments learned: the published "parameter-free" setting).
# Needs the clasp extra: pip install -e ".[clasp]". See pipeline/segmenters/clasp.py.
_target_: pipeline.segmenters.clasp.ClaspSegmenter
# null: learned by claspy; "reference": as many as the reference segments (an oracle); or an int.
n_segments: null
# claspy's window-size method ("suss", "fft", "acf"), or a size in frames, e.g. TSSB's hint as the
# stated variant segmenter.window_size=episode:window_size (off by default: ClaSP learns it).
window_size: suss
# The ClaSPs in claspy's ensemble.
n_estimators: 10
# Nearest neighbours of claspy's k-NN classifier.
k_neighbours: 3
# znormed_euclidean_distance, cinvariant_euclidean_distance or euclidean_distance.
distance: znormed_euclidean_distance
# The score of a split: roc_auc or f1.
score: roc_auc
# Stop adding ensemble members once a validated change point is found.
early_stopping: true
# claspy's test of a split: significance_test, score_threshold, or null (none).
validation: significance_test
# The test's threshold; "default": claspy's (p < 1e-15 for one series).
threshold: default
# Minimum segment length in window sizes (must exceed k_neighbours).
excl_radius: 5
# claspy's own seed (its default); claspy's draws never touch the run's other random numbers.
random_state: 2357
# Threads of claspy's numba kernels (claspy's own default is every core); never changes the
# result. The harness runs episodes in parallel through the launcher, so one thread each.
n_jobs: 1
# With several columns (motion data): first_pc (the first principal component of the
# standardised columns) or all (claspy's multivariate mode). One column is used as it is.
signal: first_pc
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "claspy's own window-size rules (Ermshaus, Schäfer & Leser 2023: SuSS, the dominant Fourier frequency, the autocorrelation's peak); ClaSP has no other setting its authors vary"
  grid:
    window_size: [suss, fft, acf]
