# Velocity-based segmentation (Fod, Mataric & Jenkins 2002; Drumwright et al. 2004).
# See pipeline/segmenters/velocity.py for exactly what is implemented.
_target_: pipeline.segmenters.velocity.VelocitySegmenter
# "msv": rests where the summed squared velocity E falls below the threshold; "zvc": zero-velocity crossings.
method: msv
# Butterworth low-pass cut-off in Hz (below fps/2), applied forwards and backwards; null: no filter.
cutoff_hz: 6.0
# A cut-off at or above fps/2 (e.g. 6 Hz on 10-fps data): "skip" the filter (nothing is above fps/2
# in a sampled signal) or "error".
above_nyquist: skip
# Butterworth order (filtfilt doubles the effective order).
filter_order: 2
# "mean": threshold = threshold * mean(E); "quantile": threshold = quantile(E, threshold).
threshold_mode: mean
# Multiple of the mean of E (> 0), or quantile in (0, 1). Not from the sources (they set it by hand);
# 0.01 leaves TUM 0-0 (rarely fully at rest) as 3 segments, 0.1 as 40. Not tuned on any reference.
threshold: 0.1
# Shortest segment in frames; shorter runs/segments are merged into a neighbour.
min_length: 3
# msv only: "crossings" (a boundary where E crosses the threshold, rests are segments) or
# "rest_minimum" (one boundary per interior rest, at its least-E frame).
boundary_at: crossings
# zvc only: zero crossings (over all dimensions) needed in the window; a float in (0, 1) is a
# fraction of the number of dimensions, rounded up (21 of TUM's 84).
zvc_min_dims: 0.25
# zvc only: odd window width in frames in which those crossings must fall.
zvc_window: 3
# The settings experiment=tuning tries (pipeline/search_space.py; not a parameter of the class).
search:
  source: "No benchmark grid exists for it: the threshold the sources set by hand (Fod, Mataric & Jenkins 2002) on a log grid around the default, both detectors, and the filter on or off"
  grid:
    method: [msv, zvc]
    threshold: [0.01, 0.03, 0.1, 0.3]
    cutoff_hz: [6.0, null]
