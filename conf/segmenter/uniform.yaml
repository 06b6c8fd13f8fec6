# Uniform segmentation with as many segments as the reference (an oracle floor), or n_segments.
# See pipeline/segmenters/uniform.py.
_target_: pipeline.segmenters.uniform.UniformSegmenter
# The number of segments (then not an oracle); null: as many as the reference (the oracle floor).
n_segments: null
