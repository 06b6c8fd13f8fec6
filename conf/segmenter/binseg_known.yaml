# Binseg as the ClaSP authors ran it on TSSB (binseg_tssb) with the number of segments given: as
# many as the reference has (an oracle baseline, marked oracle in every table; TSSB's "known" sheet).
defaults:
  - binseg
  - _self_
window_size: episode:window_size
n_segments: reference
