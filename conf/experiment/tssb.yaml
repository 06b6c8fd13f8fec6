# @package _global_
# The Time Series Segmentation Benchmark (Ermshaus, Schaefer & Leser, DAMI 2023) reproduced through
# the harness: every series with ClaSP (number of segments learned, and given), BinSeg, PELT and the
# zero baseline; the report puts the benchmark's published table beside ours.
#   tumbench experiment=tssb
#   tumbench experiment=tssb hydra/launcher=joblib hydra.launcher.n_jobs=2
#   tumbench experiment=tssb 'dataset.episodes=[Chinatown,TwoLeadECG]'     # a few series
experiment:
  name: tssb
  description: "TSSB: the 75 series with ClaSP (learned and given number of segments), BinSeg, PELT and zero, beside the published covering"
  aggregate:
    kind: tssb
  # Episodes per dataset manifest (null = all 75 series).
  episodes:
    tssb: null
  tssb:
    # Our mean covering "reproduces" the published one when within this much of it.
    margin: 0.02
    # Which published column each segmenter stands beside (evaluation/tssb_published/):
    # sheet unknown = the number of change points learned, known = given; null = not published.
    # A segmenter of the sweep named nowhere here is shown as not published (e.g. the harness's
    # own pelt: segmenter=clasp,clasp_known,binseg_tssb,pelt_tssb,zero,pelt).
    methods:
      clasp: {sheet: unknown, published: ClaSP}
      clasp_known: {sheet: known, published: ClaSP}
      binseg_tssb: {sheet: unknown, published: BinSeg}
      binseg_known: {sheet: known, published: BinSeg}
      pelt_tssb: {sheet: unknown, published: PELT}
      zero: {sheet: null, published: null}
# The benchmark's evaluation: every reference segment counts (a segment may be short; the paper's
# 1-2-frame filter is TUM Kitchen's), and change points match within 5 samples (TCPDBench's
# margin, for boundary_f1 as for f1_tcpdbench). Covering, TSSB's metric, has no parameter.
matching:
  min_reference_length: 1
  tolerance: 5
  # The chance controls are not part of the benchmark: a few draws keep them cheap on 20,000 samples.
  chance:
    draws: 20
    max_standard_error: null
# Per-episode figures would be 75 x 5 of them; the report's own table and scatter are drawn anyway.
report:
  figures: false
# One segmenter on one series may take at most this long; beyond it the record says "timeout".
segment_timeout_s: 900
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      dataset: tssb
      # ClaSP with claspy's defaults (learned window and number of segments), and with the number of
      # segments given; BinSeg and PELT with the settings the ClaSP authors' own competitor script
      # states for these series (ruptures, ar cost, pen 10, jump 5, minimum segment 5 x desc.txt's
      # window size: binseg_tssb, pelt_tssb read it as episode:window_size; their module names the
      # script). Neither the paper nor the TSSB repository states the calls behind the published
      # sheets, so this is a stated rule, not a transcript, and nothing is tuned to the sheets. The
      # harness's own pelt (l2 cost, BIC penalty log n for one column, every sample a candidate) can
      # be added to the list; it is then shown as not published.
      # pelt_tssb computes the ar cost from prefix sums (ar_solver: gram, pipeline/segmenters/binseg.py):
      # ruptures' own CostAR, the same cost by a least-squares solve per candidate segment, ran over
      # 23 CPU-minutes on the longest series (Crop: 20,700 samples); both gave the same change points
      # on the 46 series that CostAR finished.
      segmenter: clasp,clasp_known,binseg_tssb,binseg_known,pelt_tssb,zero
