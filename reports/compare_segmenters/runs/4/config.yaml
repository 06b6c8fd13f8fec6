stage: all
seed: 0
progress: true
segment_timeout_s: 900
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
  reference_streams: union
  max_length_mismatch: 1
  stride: 1
  representation: positions
  skeleton: null
  cross_check: true
  local_files: null
segmenter:
  _target_: pipeline.segmenters.velocity.VelocitySegmenter
  method: msv
  cutoff_hz: 6.0
  above_nyquist: skip
  filter_order: 2
  threshold_mode: mean
  threshold: 0.1
  min_length: 3
  boundary_at: crossings
  zvc_min_dims: 0.25
  zvc_window: 3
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
  dir: /work/pub/multirun/compare_segmenters/20261216-201543-27223/runs/4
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
