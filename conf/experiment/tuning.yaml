# @package _global_
# Every segmenter at its defaults, tuned on the other episodes (leave one out) and at its oracle
# setting (the best per episode and metric, chosen with the labels: an upper bound), as TCPDBench
# (van den Burg & Williams 2020) reports default and oracle. One job per (dataset, segmenter):
# it tries every setting of the segmenter's search space (segmenter.search in its YAML) on every
# episode; the aggregate (pipeline/stages/tuning_report.py) writes the three-way tables, mean
# ranks with a Friedman test and a critical-difference diagram, and the held-out gain.
#   tumbench experiment=tuning
#   tumbench experiment=tuning hydra/launcher=joblib hydra.launcher.n_jobs=2
#   tumbench experiment=tuning 'hydra.sweeper.params.segmenter=pelt,velocity' experiment.tuning.max_settings=5
# Fits are shared: a setting whose fit equals another's comes from the stage cache.
experiment:
  name: tuning
  description: "Every segmenter at its defaults, with settings chosen on the other episodes (held out), and at its oracle setting (upper bound, chosen with the labels), on every episode with motion"
  aggregate:
    kind: tuning
  # Episodes per dataset manifest (null = all of its episodes); leave one out needs at least 2.
  episodes:
    tum_kitchen: ['0-0', '0-2', '0-11', '0-12']
    mocap6: null
    robot_demos: null
  tuning:
    # At most this many settings per segmenter (the defaults and a random subset of the rest,
    # drawn with seed, kept in grid order); null: the whole grid.
    max_settings: 12
    seed: 0
    # The metrics each setting is chosen on (one choice per metric, as TCPDBench); each needs a
    # direction in the metric registry (higher_is_better).
    metrics: [similarity, boundary_f1, covering, f1_tcpdbench]
    # The level of the Friedman test and of the Nemenyi critical difference.
    alpha: 0.05
# Settings x episodes fits per job; the chance controls with fewer draws keep the scoring cheap.
matching:
  chance:
    draws: 100
    max_standard_error: null
report:
  figures: false
segment_timeout_s: 900
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      dataset: tum_kitchen,mocap6,robot_demos
      segmenter: pca_bic_gmm,velocity,kernel_cpd,pelt,hmm,uniform
