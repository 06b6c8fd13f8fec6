stage: all
seed: 0
progress: true
segment_timeout_s: 900
imports: []
cache_dir: /work/pub/.cache/tumbench
strict: false
dataset:
  _target_: pipeline.datasets.load_dataset
  manifest: mocap6
  mirror: /work/shared/data
  download_dir: null
  cache_dir: renamed
  progress: true
  download_deadline_s: 1800
  episodes: null
  reference_streams: action
  stride: 1
segmenter:
  _target_: pipeline.segmenters.pca_bic_gmm.PcaBicGmmSegmenter
  ratio_range:
  - 0.9
  - 1.0
  n_dims: 5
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
  experiment_name: tumbench/compare_segmenters
report:
  dir: /work/pub/multirun/compare_segmenters/20261216-201543-27223/runs/12
  figures: false
  dpi: 120
  study_results: /work/pub/reports/reproduction_study/study.csv
experiment:
  name: compare_segmenters
  description: Every segmenter on TUM Kitchen 0-0, the 6 CMU mocap6 sequences and
    the 18 KUKA robot demonstrations
  aggregate:
    kind: leaderboard
  episodes:
    tum_kitchen:
    - 0-0
    mocap6: null
    robot_demos: null
