# PELT as the ClaSP authors ran it on TSSB: the minimum segment is 5 times the series' window
# size from desc.txt (episode metadata window_size). Only for data sets that declare that key.
defaults:
  - pelt_ar
  - _self_
window_size: episode:window_size
