# PELT as the ClaSP authors ran it on TSSB: the minimum segment is 5 times the series' window
# size from desc.txt (episode metadata window_size). Only for data sets that declare that key.
defaults:
  - pelt_ar
  - _self_
window_size: episode:window_size
# The same ar cost from prefix sums (binseg.py, GramCostAR): ruptures' own CostAR solves a
# least-squares problem on every candidate segment's rows, which ran over 23 CPU-minutes on
# Crop (20,700 samples). Both gave identical change points on the 46 TSSB series (up to 4,896
# samples) that CostAR finished, in a third of the CPU time.
ar_solver: gram
