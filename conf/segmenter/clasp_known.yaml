# ClaSP with the number of segments given: as many as the reference has (an oracle baseline,
# marked oracle in every table), and claspy's split validation off, so that the given number is
# not learned again (TSSB's "known" sheet). See pipeline/segmenters/clasp.py.
defaults:
  - clasp
  - _self_
n_segments: reference
validation: null
