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
  _target_: pipeline.segmenters.binseg.BinsegSegmenter
  model: ar
  pen: 10.0
  n_segments: null
  window_size: episode:window_size
  min_size_windows: 5
  min_size: 5
  jump: 5
  signal: first_pc
  ar_solver: lstsq
  search:
    source: 'TCPDBench (van den Burg & Williams 2020, abed_conf.py): manual penalties
      numpy.logspace(-3, 3, 101), with ruptures'' ar and l2 costs'
    grid:
      model:
      - ar
      - l2
      pen:
        logspace:
        - -3
        - 3
        - 101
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
  dir: /work/pub/multirun/tssb/20261218-193651-27355/runs/2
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
