# Binseg as the ClaSP authors ran it on TSSB (binseg_tssb) with the number of segments given: as
# many as the reference has (an oracle baseline, marked oracle in every table; TSSB's "known" sheet).
defaults:
  - binseg
  - _self_
window_size: episode:window_size
n_segments: reference
# With the number of segments given, the penalty decides nothing: only the cost is searched.
search:
  source: "TCPDBench (van den Burg & Williams 2020, abed_conf.py): ruptures' ar and l2 costs; the penalty is unused with the count given"
  grid:
    model: [ar, l2]
