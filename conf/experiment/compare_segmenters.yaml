# @package _global_
# Every segmenter on every episode with motion of every dataset, and one leaderboard.
#   tumbench experiment=compare_segmenters
#   tumbench experiment=compare_segmenters hydra/launcher=joblib hydra.launcher.n_jobs=2
experiment:
  name: compare_segmenters
  # What it measures; the report adds what ran (its segmenters, datasets and episodes).
  description: "Every segmenter's similarity beside its chance level, boundary F1 and covering, ranked on each dataset"
  aggregate:
    kind: leaderboard
  # Episodes per dataset manifest (null = all of its episodes).
  episodes:
    tum_kitchen: ['0-0']
    mocap6: null
    robot_demos: null
# One segmenter on one episode may take at most this long; beyond it the record says "timeout".
segment_timeout_s: 900
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      dataset: tum_kitchen,mocap6,robot_demos
      # clasp and binseg are univariate as published: on these multivariate data sets they segment
      # the first principal component of the standardised variables (their `signal: first_pc`).
      # clasp needs the clasp extra (pip install -e ".[clasp]"; the test extra carries it).
      segmenter: pca_bic_gmm,pca_bic_gmm_no_pca,pca_bic_gmm_fixed_k,pca_bic_gmm_fixed_dims,velocity,kernel_cpd,pelt,hmm,clasp,binseg,uniform
