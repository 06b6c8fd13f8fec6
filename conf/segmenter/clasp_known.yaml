# ClaSP with the number of segments given: as many as the reference has (an oracle baseline,
# marked oracle in every table), and claspy's split validation off, so that the given number is
# not learned again (TSSB's "known" sheet). See pipeline/segmenters/clasp.py.
defaults:
  - clasp
  - _self_
n_segments: reference
validation: null
# Every ensemble member, as before claspy had early stopping (claspy commit d6bd504, 2023-03-01,
# after the published sheets of 2023-02-16): with validation off, an unvalidated split always
# counts as found, so early stopping would end each ensemble at its first member (the whole range).
early_stopping: false
