stage: all
seed: 0
progress: true
segment_timeout_s: null
imports: []
cache_dir: /work/pub/.cache/tumbench
strict: false
dataset:
  _target_: pipeline.datasets.load_dataset
  manifest: tum_kitchen
  mirror: /work/shared/data
  download_dir: null
  cache_dir: renamed
  progress: true
  download_deadline_s: 1800
  episodes:
  - 0-0
  - 0-2
  - 0-11
  - 0-12
  reference_streams: union
  max_length_mismatch: 1
  stride: 1
  representation: positions
  skeleton: null
  cross_check: true
  local_files: null
segmenter:
  _target_: pipeline.segmenters.pca_bic_gmm.PcaBicGmmSegmenter
  ratio_range:
  - 0.9
  - 1.0
  n_dims: null
  n_components: null
  k_min: 1
  k_max: null
  k_search: coarse_to_fine
  coarse_points: 16
  init: time
  standardize: covariance
  reg_covar: ppca_or_resolution
  time_reg_covar: 0.08333333333333333
  time_scale: 1.0
  tol: 0.001
  max_iter: 100
  n_init: 1
  random_state: 0
  selection: most_gaussians
  sweep_cache: /work/pub/.cache/tumbench/pca_bic_gmm_sweep
  fit_store: /work/pub/.cache/tumbench/gmm_fits
  fit_store_max_mb: 2048
  n_jobs: 2
matching:
  min_reference_length: 3
  tolerance: 4
  reading: both_ends
  rule: optimal
  curve_rules:
  - optimal
  - greedy_reference
  - greedy_nearest
  - many_to_one
  - ruptures
  curve_readings: null
  tolerances:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  - 10
  boundary_margin: null
  chance:
    draws: 1000
    max_standard_error: 0.005
    level: 0.95
    seed: 0
tracking:
  enabled: true
  uri: sqlite:////work/pub/mlflow.db
  experiment_name: tumbench/ablation_tolerance
report:
  dir: /work/pub/outputs/ablation_tolerance/20261216-201533-27135-defaults
  figures: true
  dpi: 120
  study_results: /work/pub/reports/reproduction_study/study.csv
experiment:
  name: ablation_tolerance
  episodes:
    tum_kitchen:
    - 0-0
    - 0-2
    - 0-11
    - 0-12
  description: Similarity against tolerance tau = 0..10 frames and the matching rule,
    with the fitted segmentations of fig13 (no refits)
