# PELT with the ClaSP authors' TSSB settings: ruptures.Pelt with the ar cost, pen 10, jump 5, a
# minimum segment of 5 window sizes or min_size frames. The harness's `pelt` keeps its own rule
# (l2, BIC penalty). See pipeline/segmenters/binseg.py.
_target_: pipeline.segmenters.binseg.PeltArSegmenter
model: ar
pen: 10.0
# PELT's penalty decides the number of change points: only null.
n_segments: null
# A window size in frames; null here. pelt_tssb reads TSSB's hint.
window_size: null
min_size_windows: 5
min_size: 5
jump: 5
signal: first_pc
