# Gaussian HMM (hmmlearn), number of states by BIC, boundaries at Viterbi state changes.
# See pipeline/segmenters/hmm.py for exactly what is implemented.
_target_: pipeline.segmenters.hmm.GaussianHmmSegmenter
# Candidate numbers of states (a sparse grid over 2..30: 12 fits instead of the 39 of 2..40).
n_states: [2, 4, 6, 8, 10, 12, 15, 18, 21, 24, 27, 30]
# true: read n_states as [min, max], every integer in between.
n_states_range: false
# Per-state emission covariance: "full" or "diag".
covariance_type: full
# PCA after standardising: an int (components) or a float in (0,1) (variance ratio; 0.9 keeps 5 on
# TUM 0-0), or null (none: 84-dim full covariances are ill-posed for ~1200 frames).
pca_components: 0.9
# The old name of pca_components, renamed because n_components is the number of states in hmmlearn and K in the paper's segmenter:
# a value given here is used as pca_components, with a warning before any work.
n_components: renamed
# Standardise every column before the PCA.
standardize: true
# Maximum Baum-Welch iterations per fit.
n_iter: 100
# Baum-Welch convergence threshold on the log-likelihood gain.
tol: 0.01
# Shortest state run in frames; shorter runs join the neighbour state that explains them better.
min_duration: 3
# Seed of the k-means initialisation: the run's seed (top-level `seed`).
random_state: ${seed}
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "No benchmark grid exists for it: the choices this config states and the sources leave open (emission covariance, PCA variance ratio, shortest state run)"
  grid:
    covariance_type: [full, diag]
    pca_components: [0.8, 0.9, 0.95]
    min_duration: [1, 3, 10]
