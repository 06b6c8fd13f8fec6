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
# Where the stage cache (fitted segmentations, keyed by a hash of their inputs) lives.
cache_dir: ${hydra:runtime.cwd}/.cache/tumbench

hydra:
  callbacks:
    tumbench_sweep:
      _target_: pipeline.hydra_callbacks.SweepCallback
  job:
    chdir: false
  run:
    dir: outputs/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
