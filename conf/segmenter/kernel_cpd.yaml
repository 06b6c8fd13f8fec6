# Kernel change-point detection, ruptures.KernelCPD (exact penalised search, jump=1).
# See pipeline/segmenters/changepoint.py for the penalty rule and why it is BIC-like.
_target_: pipeline.segmenters.changepoint.KernelCPDSegmenter
# "rbf" (changes in distribution) or "linear" (changes in mean, the l2 cost).
kernel: rbf
# rbf bandwidth in exp(-gamma ||x-y||^2); null: ruptures' median heuristic.
gamma: null
# Shortest segment in frames.
min_size: 3
# Penalty per change point; null: pen = pen_scale * p * log(n) (p = 1 for rbf, d for linear).
pen: null
# c in the BIC-like penalty; 1 is BIC for the linear kernel.
pen_scale: 1.0
# Standardise every column (zero mean, unit variance) before the search.
standardize: true
# PCA after standardising: null none, an int that many components, a float in (0,1) a variance ratio.
pca_components: null
# The old name of pca_components, renamed because n_components is K in the paper's segmenter:
# a value given here is used as pca_components, with a warning before any work.
n_components: renamed
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "TCPDBench (van den Burg & Williams 2020, abed_conf.py): KCPA's penalties (cost) numpy.logspace(-3, 3, 101), here with both kernels of the class"
  grid:
    kernel: [rbf, linear]
    pen: {logspace: [-3, 3, 101]}
