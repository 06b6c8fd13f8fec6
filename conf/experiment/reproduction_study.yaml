# @package _global_
# The reproduction study: every choice the paper leaves open, varied one factor at a time from the
# defaults, plus the reference choices (label streams, short-segment threshold), on every episode
# with motion of the Fig. 13 set. One job per setting (experiment.variant); the aggregate
# (pipeline/stages/study.py) writes a table, a lift-against-setting figure and one generated
# paragraph per factor to the sweep's folder, multirun/reproduction_study/<sweep>/; published to
# reports/reproduction_study/ (tumbench-publish), it is what the fig13 report reads.
#   tumbench experiment=reproduction_study
# Fits are shared: a setting whose fit equals another's (selection rule, streams, threshold) comes
# from the stage cache, and every (data, D', settings) sweep is stored once (segmenter.sweep_cache),
# so the default's fits are fig13's and a setting that changes a few D' refits only those.
# One setting alone: `tumbench experiment=reproduction_study hydra.mode=RUN 'experiment.variant=init:kmeans'`.
experiment:
  name: reproduction_study
  episodes:
    tum_kitchen: ['0-0', '0-2', '0-11', '0-12']
  description: "Each unstated choice of the paper's method varied one at a time from the defaults: D', K, cap-bound D', segment-length CV, similarity under every reading beside its chance level, lift, p-value, runtime"
  aggregate:
    kind: study
  variant: default
  variants:
    default: {}
    # All of the previous defaults at once: a negligible noise floor on every variable.
    previous_defaults:1e-6: {segmenter.reg_covar: 1.0e-6, segmenter.time_reg_covar: null}
    # The noise floor of Psi' (mm^2): today's negligible value and each principled estimate alone.
    reg_covar:1e-6: {segmenter.reg_covar: 1.0e-6}
    reg_covar:ppca: {segmenter.reg_covar: ppca}
    reg_covar:resolution: {segmenter.reg_covar: resolution}
    # The time coordinate's regulariser: the spatial floor's number (one regulariser for all).
    time_reg_covar:same_as_spatial: {segmenter.time_reg_covar: null}
    # The time coordinate's scale: seconds instead of frames.
    time_scale:0.04: {segmenter.time_scale: 0.04}
    # EM initialisation.
    init:kmeans: {segmenter.init: kmeans}
    # EM stopping: a tighter tolerance; a 10-iteration budget.
    tol:1e-4: {segmenter.tol: 1.0e-4}
    max_iter:10: {segmenter.max_iter: 10}
    # Standardisation before PCA.
    standardize:correlation: {segmenter.standardize: correlation}
    # The K range's top below the frames' cap.
    k_max:50: {segmenter.k_max: 50}
    # The selection rule across D' (no refit: applied to the stored per-D' sweeps).
    selection:lowest_bic: {segmenter.selection: lowest_bic}
    # Reference choices (no refit: evaluation only).
    reference_streams:hands: {dataset.reference_streams: hands}
    reference_streams:lefthand: {dataset.reference_streams: lefthand}
    reference_streams:righthand: {dataset.reference_streams: righthand}
    reference_streams:trunk: {dataset.reference_streams: trunk}
    min_reference_length:1: {matching.min_reference_length: 1}
    min_reference_length:2: {matching.min_reference_length: 2}
    min_reference_length:5: {matching.min_reference_length: 5}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      experiment.variant: default,previous_defaults:1e-6,reg_covar:1e-6,reg_covar:ppca,reg_covar:resolution,time_reg_covar:same_as_spatial,time_scale:0.04,init:kmeans,tol:1e-4,max_iter:10,standardize:correlation,k_max:50,selection:lowest_bic,reference_streams:hands,reference_streams:lefthand,reference_streams:righthand,reference_streams:trunk,min_reference_length:1,min_reference_length:2,min_reference_length:5
