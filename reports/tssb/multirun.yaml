hydra:
  run:
    dir: outputs/${experiment.name}/${tumbench_run_id:}-${tumbench_slug:${hydra.job.override_dirname}}
  sweep:
    dir: multirun/${experiment.name}/${tumbench_run_id:}
    subdir: runs/${hydra.job.num}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      dataset: tssb
      segmenter: clasp,clasp_known,binseg_tssb,binseg_known,pelt_tssb,zero
  help:
    app_name: tumbench
    header: 'tumbench: segment motion-capture episodes and score the segments against
      the TUM Kitchen

      labels, after Lee, Suh, Calinon & Johansson, "Learning Basis Skills by Autonomous

      Segmentation of Humanoid Motion Trajectories" (Humanoids 2012), Fig. 13.

      '
    footer: "Examples:\n  tumbench                                          # Fig.\
      \ 13: the paper's method on 0-0, 0-2, 0-11, 0-12\n  tumbench matching.tolerance=3\
      \ matching.reading=averaged\n  tumbench segmenter=kernel_cpd dataset.episodes=[0-0]\n\
      \  tumbench experiment=reproduction_study            # every unstated choice,\
      \ one at a time\n  tumbench stage=data dataset.episodes=null         # fetch,\
      \ verify, parse; print the episodes\nEach run writes to its own folder (printed\
      \ at the end); `tumbench-publish <folder>` copies a\nfinished run into the committed\
      \ reports/. Results are also in MLflow:\n  mlflow ui --backend-store-uri sqlite:///mlflow.db\n\
      `tumbench --cfg job --resolve` prints the resolved config; `tumbench --hydra-help`\
      \ Hydra's options.\n"
    template: '${hydra.help.header}

      == Config groups (group=option; experiment= picks a study) ==


      $APP_CONFIG_GROUPS


      == Any value can be overridden (key=value), e.g. segmenter.reg_covar=1e-6 ==


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks:
    tumbench_sweep:
      _target_: pipeline.hydra_callbacks.SweepCallback
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra/launcher=joblib
    - hydra.launcher.n_jobs=2
    task:
    - experiment=tssb
    - tracking=none
    - progress=false
  job:
    name: app
    chdir: false
    override_dirname: tracking=none
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - experiment
        - hydra.searchpath
        - cache_dir
        - progress
        - dataset.progress
        - dataset.mirror
        - dataset.download_dir
        - dataset.cache_dir
        - tracking.uri
        - report.dir
        - report.figures
        - report.dpi
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/pub
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/pub/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      experiment: tssb
      report: default
      tracking: none
      matching: paper
      segmenter: pca_bic_gmm
      dataset: tum_kitchen
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: joblib
      hydra/output: default
  verbose: false
stage: all
seed: 0
progress: false
segment_timeout_s: 900
imports: []
cache_dir: ${hydra:runtime.cwd}/.cache/tumbench
strict: false
dataset:
  _target_: pipeline.datasets.load_dataset
  manifest: tum_kitchen
  mirror: ${oc.env:TUMBENCH_DATA_MIRROR,null}
  download_dir: null
  cache_dir: renamed
  progress: true
  download_deadline_s: 1800
  episodes: ${oc.select:experiment.episodes.${tumbench_manifest_name:${dataset.manifest}},null}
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
  random_state: ${seed}
  selection: most_gaussians
  sweep_cache: ${cache_dir}/pca_bic_gmm_sweep
  fit_store: ${cache_dir}/gmm_fits
  fit_store_max_mb: 2048
  max_memory_mb: null
  n_jobs: 2
  search:
    source: 'The reproduction study''s factors (conf/experiment/reproduction_study.yaml),
      jointly: every choice Lee et al. (2012) leave open'
    grid:
      reg_covar:
      - ppca_or_resolution
      - 1.0e-06
      - ppca
      - resolution
      time_reg_covar:
      - 0.08333333333333333
      - null
      time_scale:
      - 1.0
      - 0.04
      init:
      - time
      - kmeans
      tol:
      - 0.001
      - 0.0001
      max_iter:
      - 100
      - 10
      standardize:
      - covariance
      - correlation
      k_max:
      - null
      - 50
      selection:
      - most_gaussians
      - lowest_bic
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
    seed: ${seed}
tracking:
  enabled: false
  uri: null
  experiment_name: null
report:
  dir: ${hydra:runtime.output_dir}
  figures: false
  dpi: 120
  study_results: ${hydra:runtime.cwd}/reports/reproduction_study/study.csv
  tuning_results: ${hydra:runtime.cwd}/reports/tuning/sweep_results.csv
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
