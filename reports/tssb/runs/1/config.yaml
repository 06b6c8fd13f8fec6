stage: all
seed: 0
progress: false
segment_timeout_s: 900
imports: []
cache_dir: /work/pub/.cache/tumbench
strict: false
dataset:
  _target_: pipeline.datasets.load_dataset
  manifest: tssb
  mirror: /work/shared/data
  download_dir: null
  cache_dir: renamed
  progress: true
  download_deadline_s: 1800
  episodes: null
  reference_streams: segment
  stride: 1
segmenter:
  _target_: pipeline.segmenters.clasp.ClaspSegmenter
  n_segments: reference
  window_size: suss
  n_estimators: 10
  k_neighbours: 3
  distance: znormed_euclidean_distance
  score: roc_auc
  early_stopping: false
  validation: null
  threshold: default
  excl_radius: 5
  random_state: 2357
  n_jobs: 1
  signal: first_pc
  search:
    source: 'claspy''s own window-size rules (Ermshaus, Schäfer & Leser 2023: SuSS,
      the dominant Fourier frequency, the autocorrelation''s peak); ClaSP has no other
      setting its authors vary'
    grid:
      window_size:
      - suss
      - fft
      - acf
matching:
  min_reference_length: 1
  tolerance: 5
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
    draws: 20
    max_standard_error: null
    level: 0.95
    seed: 0
tracking:
  enabled: false
  uri: null
  experiment_name: null
report:
  dir: /work/pub/multirun/tssb/20261218-193651-27355/runs/1
  figures: false
  dpi: 120
  study_results: /work/pub/reports/reproduction_study/study.csv
  tuning_results: /work/pub/reports/tuning/sweep_results.csv
experiment:
  name: tssb
  description: 'TSSB: the 75 series with ClaSP (learned and given number of segments),
    BinSeg, PELT and zero, beside the published covering'
  aggregate:
    kind: tssb
  episodes:
    tssb: null
  tssb:
    margin: 0.02
    methods:
      clasp:
        sheet: unknown
        published: ClaSP
      clasp_known:
        sheet: known
        published: ClaSP
      binseg_tssb:
        sheet: unknown
        published: BinSeg
      binseg_known:
        sheet: known
        published: BinSeg
      pelt_tssb:
        sheet: unknown
        published: PELT
      zero:
        sheet: null
        published: null
