# tumbench: one config group per swappable part. `tumbench --cfg job` prints the resolved config.
defaults:
  - _self_
  - dataset: tum_kitchen
  - segmenter: pca_bic_gmm
  - matching: paper
  - tracking: mlflow
  - report: default
  - experiment: fig13

# Which stage to run: data | segment | evaluate | report | all (data -> segment -> evaluate -> report).
stage: all
# Seed of every random choice (EM initialisation, ...): same config + seed => same numbers.
seed: 0
# Progress bars over episodes (log lines are written either way).
progress: true
# A segmenter that runs longer than this on one episode is stopped and recorded as timed out
# (null = no limit). Either way the fit runs in a child process group, killed as a whole.
segment_timeout_s: null
# Python modules imported before anything runs (and before the settings are checked), e.g. a
# module that registers a metric of your own (docs/how-to/add-metric.md): [mymetrics.longest_segment].
imports: []
# The root of tumbench's caches: the stage cache (fitted segmentations, keyed by a hash of their
# inputs) and the paper segmenter's sweep cache and fit store. Downloads go to dataset.download_dir.
cache_dir: ${hydra:runtime.cwd}/.cache/tumbench
# Exit non-zero when any episode failed, timed out or had a data error (otherwise only when every
# episode did). Bad settings always exit non-zero, before any work.
strict: false

hydra:
  # `tumbench --help`: the tool's own text (Hydra's flags: `tumbench --hydra-help`).
  help:
    app_name: tumbench
    header: |
      tumbench: segment motion-capture episodes and score the segments against the TUM Kitchen
      labels, after Lee, Suh, Calinon & Johansson, "Learning Basis Skills by Autonomous
      Segmentation of Humanoid Motion Trajectories" (Humanoids 2012), Fig. 13.
    footer: |
      Examples:
        tumbench                                          # Fig. 13: the paper's method on 0-0, 0-2, 0-11, 0-12
        tumbench matching.tolerance=3 matching.reading=averaged
        tumbench segmenter=kernel_cpd dataset.episodes=[0-0]
        tumbench experiment=reproduction_study            # every unstated choice, one at a time
        tumbench stage=data dataset.episodes=null         # fetch, verify, parse; print the episodes
      Each run writes to its own folder (printed at the end); `tumbench-publish <folder>` copies a
      finished run into the committed reports/. Results are also in MLflow:
        mlflow ui --backend-store-uri sqlite:///mlflow.db
      `tumbench --cfg job --resolve` prints the resolved config; `tumbench --hydra-help` Hydra's options.
    template: |
      ${hydra.help.header}
      == Config groups (group=option; experiment= picks a study) ==

      $APP_CONFIG_GROUPS

      == Any value can be overridden (key=value), e.g. segmenter.reg_covar=1e-6 ==

      ${hydra.help.footer}
  callbacks:
    tumbench_sweep:
      _target_: pipeline.hydra_callbacks.SweepCallback
  # Every run writes into a folder of its own (the report goes there too: report.dir); the
  # committed reports/ changes only through `tumbench-publish <run folder>`. The process id makes
  # the folder unique when several runs start in the same second.
  run:
    dir: outputs/${experiment.name}/${tumbench_run_id:}-${tumbench_slug:${hydra.job.override_dirname}}
  sweep:
    dir: multirun/${experiment.name}/${tumbench_run_id:}
    subdir: runs/${hydra.job.num}
  job:
    chdir: false
    config:
      override_dirname:
        # The experiment (already in the path), and paths and switches that do not change the
        # numbers stay out of the folder name.
        exclude_keys: [experiment, hydra.searchpath, cache_dir, progress, dataset.progress, dataset.mirror,
                       dataset.download_dir, dataset.cache_dir, tracking.uri, report.dir, report.figures,
                       report.dpi]
