"""tumbench evaluation: segments, matching (readings and rules), chance-level controls, metrics and
tables. It never imports the pipeline.

Segment convention, used everywhere in tumbench: frames are 0-based; a segment is the half-open
frame range ``[start, end)``: ``start`` is its first frame and ``end`` is one past its last frame,
so its length is ``end - start`` and consecutive segments share a boundary
(``segments[k].end == segments[k + 1].start``).
"""
