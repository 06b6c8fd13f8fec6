stage: all
seed: 0
progress: false
segment_timeout_s: null
imports: []
cache_dir: /work/pub/.cache/tumbench
strict: false
dataset:
  _target_: pipeline.datasets.tum_kitchen.TumKitchen
  manifest: tum_kitchen
  mirror: /work/shared/data
  cache_dir: null
  progress: true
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
  time_scale: 0.04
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
  curve_rules: null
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
  experiment_name: tumbench/reproduction_study
report:
  dir: /work/pub/multirun/reproduction_study/20261216-141421-29621/runs/6
  figures: true
  dpi: 120
  study_results: /work/pub/reports/reproduction_study/study.csv
experiment:
  name: reproduction_study
  episodes:
    tum_kitchen:
    - 0-0
    - 0-2
    - 0-11
    - 0-12
  description: 'Each unstated choice of the paper''s method varied one at a time from
    the defaults: D'', K, cap-bound D'', segment-length CV, similarity under every
    reading beside its chance level, lift, p-value, runtime'
  aggregate:
    kind: study
  variant: time_scale:0.04
  variants:
    default: {}
    previous_defaults:1e-6:
      segmenter.reg_covar: 1.0e-06
      segmenter.time_reg_covar: null
    reg_covar:1e-6:
      segmenter.reg_covar: 1.0e-06
    reg_covar:ppca:
      segmenter.reg_covar: ppca
    reg_covar:resolution:
      segmenter.reg_covar: resolution
    time_reg_covar:same_as_spatial:
      segmenter.time_reg_covar: null
    time_scale:0.04:
      segmenter.time_scale: 0.04
    init:kmeans:
      segmenter.init: kmeans
    tol:1e-4:
      segmenter.tol: 0.0001
    max_iter:10:
      segmenter.max_iter: 10
    standardize:correlation:
      segmenter.standardize: correlation
    k_max:50:
      segmenter.k_max: 50
    selection:lowest_bic:
      segmenter.selection: lowest_bic
    reference_streams:hands:
      dataset.reference_streams: hands
    reference_streams:lefthand:
      dataset.reference_streams: lefthand
    reference_streams:righthand:
      dataset.reference_streams: righthand
    reference_streams:trunk:
      dataset.reference_streams: trunk
    min_reference_length:1:
      matching.min_reference_length: 1
    min_reference_length:2:
      matching.min_reference_length: 2
    min_reference_length:5:
      matching.min_reference_length: 5
