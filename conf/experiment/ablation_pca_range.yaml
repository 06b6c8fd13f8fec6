# @package _global_
# The PCA range of the paper's method: the lower bound of the cumulative-ratio range (0.80..0.99),
# its upper bound (0.99..1.0), and a fixed D' instead of a range. One job per variant:
#   tumbench experiment=ablation_pca_range                      (sequential)
#   tumbench experiment=ablation_pca_range hydra/launcher=joblib (2 jobs at a time)
# Run a single variant with `hydra.mode=RUN experiment.variant=fixed_d8` (a plain run: its report
# goes to outputs/ablation_pca_range/<run>/).
experiment:
  name: ablation_pca_range
  # Episodes per dataset manifest (datasets without an entry run the episodes of their config).
  episodes:
    tum_kitchen: ['0-0', '0-2', '0-11', '0-12']
  description: "Similarity, D' and K of the paper's method against the PCA ratio range and a fixed D'"
  aggregate:
    kind: ablation
  variant: lower_0.90
  variants:
    lower_0.80: {segmenter.ratio_range: [0.80, 1.0]}
    lower_0.85: {segmenter.ratio_range: [0.85, 1.0]}
    lower_0.90: {segmenter.ratio_range: [0.90, 1.0]}
    lower_0.95: {segmenter.ratio_range: [0.95, 1.0]}
    lower_0.99: {segmenter.ratio_range: [0.99, 1.0]}
    upper_0.99: {segmenter.ratio_range: [0.90, 0.99]}
    upper_0.995: {segmenter.ratio_range: [0.90, 0.995]}
    upper_0.999: {segmenter.ratio_range: [0.90, 0.999]}
    fixed_d2: {segmenter.n_dims: [2]}
    fixed_d4: {segmenter.n_dims: [4]}
    fixed_d8: {segmenter.n_dims: [8]}
    fixed_d16: {segmenter.n_dims: [16]}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      experiment.variant: lower_0.80,lower_0.85,lower_0.90,lower_0.95,lower_0.99,upper_0.99,upper_0.995,upper_0.999,fixed_d2,fixed_d4,fixed_d8,fixed_d16
