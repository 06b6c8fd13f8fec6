# Uniform segmentation with as many segments as the reference (an oracle floor), or n_segments.
# See pipeline/segmenters/uniform.py.
_target_: pipeline.segmenters.uniform.UniformSegmenter
# The number of segments (then not an oracle); null: as many as the reference (the oracle floor).
n_segments: null
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "None: the oracle floor has no setting of its own (n_segments would make it another method)"
  grid: {}
