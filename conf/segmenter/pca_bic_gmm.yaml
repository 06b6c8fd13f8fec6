# The paper's segmenter (Lee, Suh, Calinon & Johansson 2012): PCA, BIC-selected GMM over [t, Psi'],
# segmentation points where the dominant time responsibility h_i(t) changes (eq. 7).
# See pipeline/segmenters/pca_bic_gmm.py; t is the frame index, Psi' the PCA scores in input units.
_target_: pipeline.segmenters.pca_bic_gmm.PcaBicGmmSegmenter
# D' candidates: every D' whose cumulative explained-variance ratio lies in [low, high].
ratio_range: [0.9, 1.0]
# Fixed D' (an int, a list of ints, or "all": no PCA) instead of ratio_range; null: use ratio_range.
n_dims: null
# Fixed K (the paper's "number of skills as a prior"; "reference": as many as the reference
# segments, an oracle); null: choose K by BIC.
n_components: null
# K range of the BIC sweep; k_max null = floor(N / (D'+2)), the most Gaussians the frames allow
# (larger values are capped with a warning).
k_min: 1
k_max: null
# K search per D': coarse_to_fine (heuristic, checked by benchmarks/bench_sweep.py) or exhaustive.
k_search: coarse_to_fine
# Coarse-grid size of coarse_to_fine.
coarse_points: 16
# Every choice below is one the paper leaves open; each default follows a stated principle that
# uses neither the labels nor the paper's numbers (docs/background/unstated.md).
# EM initialisation: time (equal time bins, as the method authors' pbdlib; deterministic) or kmeans.
init: time
# PCA of the variables as measured (covariance: every TUM variable is in mm) or standardised (correlation).
standardize: covariance
# Noise floor on the covariance diagonal of Psi', in the data's units^2 (mm^2 on TUM Kitchen): a
# number, or estimated per D' from the motion: ppca (probabilistic PCA's noise variance, the mean
# discarded eigenvalue; Tipping & Bishop 1999), resolution (second-difference white-noise
# variance), or ppca_or_resolution (the larger of the two).
reg_covar: ppca_or_resolution
# The time coordinate's regulariser in frames^2: 1/12 = variance of rounding an instant to its
# frame. null = the same number as the spatial floor.
time_reg_covar: 0.08333333333333333
# Time units per frame (1 = frames, 0.04 = seconds at 25 Hz); the time regulariser scales with it.
time_scale: 1.0
# EM stopping: change of the mean log-likelihood per frame (nats), and the iteration budget.
tol: 1.0e-3
max_iter: 100
n_init: 1
# Seeds k-means (init: kmeans; the time-based init is deterministic): the run's seed (top-level `seed`).
random_state: ${seed}
# Which D' is kept among the BIC-optimal GMMs of every D': most_gaussians (the paper's) or
# lowest_bic. Applied after the sweep: changing it refits nothing (see sweep_cache).
selection: most_gaussians
# Per-D' sweep results, keyed by their exact EM input and settings: an identical (data, settings)
# pair is never fitted twice. null = keep nothing.
sweep_cache: ${cache_dir}/pca_bic_gmm_sweep
# Single (D', K) EM fits, keyed by the EM input, K, every EM setting and the EM code: sweeps that
# differ in their K range or search, or in anything above the fit, share every identical fit,
# across processes and hosts (a shared folder works). null = keep nothing. Bound in MiB (least
# recently used fits go first); clear with `python -m pipeline.gmm.fit_store --clear <dir>`.
fit_store: ${cache_dir}/gmm_fits
fit_store_max_mb: 2048
# The memory the BIC sweep may use, in MiB (null: what the machine has available). Its peak is
# estimated before any fit (N x K x (D'+1) numbers per EM iteration, at the top K of every D'
# fitted at once); a sweep that would need more is refused, with the k_max that would fit.
max_memory_mb: null
# D' candidates fitted in parallel (joblib; the class defaults to 1, this config asks for 2); results do not
# depend on it. Use 1 inside a parallel sweep (hydra/launcher=joblib) to avoid oversubscription.
n_jobs: 2
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class):
# every factor of the reproduction study (conf/experiment/reproduction_study.yaml), jointly.
search:
  source: "The reproduction study's factors (conf/experiment/reproduction_study.yaml), jointly: every choice Lee et al. (2012) leave open"
  grid:
    reg_covar: [ppca_or_resolution, 1.0e-6, ppca, resolution]
    time_reg_covar: [0.08333333333333333, null]
    time_scale: [1.0, 0.04]
    init: [time, kmeans]
    tol: [1.0e-3, 1.0e-4]
    max_iter: [100, 10]
    standardize: [covariance, correlation]
    k_max: [null, 50]
    selection: [most_gaussians, lowest_bic]
