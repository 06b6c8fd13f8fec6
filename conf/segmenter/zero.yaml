# TCPDBench's zero baseline: no change point at all, one segment over the whole series, the
# floor every segmenter must beat. See pipeline/segmenters/zero.py.
_target_: pipeline.segmenters.zero.ZeroSegmenter
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "None: the floor has no setting of its own"
  grid: {}
