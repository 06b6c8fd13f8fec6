# PELT with a ruptures cost, ruptures.Pelt (jump=1).
# See pipeline/segmenters/changepoint.py for the penalty rule and why it is BIC-like.
_target_: pipeline.segmenters.changepoint.PeltSegmenter
# Segment cost: "l2" (mean), "rbf" (distribution), "normal" (mean and covariance; min_size > dims).
model: l2
# Shortest segment in frames.
min_size: 3
# Penalty per change point; null: pen = pen_scale * p * log(n) (p = d for l2, d + d(d+1)/2 for normal, 1 for rbf).
pen: null
# c in the BIC-like penalty; 1 is BIC for l2 and normal.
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
  source: "TCPDBench (van den Burg & Williams 2020, abed_conf.py): PELT's manual penalties numpy.logspace(-3, 3, 101), here with the costs of ruptures for its cost functions"
  grid:
    model: [l2, rbf]
    pen: {logspace: [-3, 3, 101]}
