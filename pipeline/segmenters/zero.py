"""The zero baseline: no change point at all, one segment over the whole series.

Source: G. J. J. van den Burg, C. K. I. Williams, "An evaluation of change point detection
algorithms", arXiv:2003.06222, 2020 (TCPDBench, https://github.com/alan-turing-institute/TCPDBench):
its ``zero`` method "always returns no change points" and is the floor every detector there is
compared with.

What is implemented, exactly: ``boundaries_`` is empty whatever the data; the segmentation is the
single segment ``[0, n_frames)``. Its covering (van den Burg & Williams 2020, eq. 2) is
``sum(|A|**2) / n**2`` over the reference segments A: every reference segment is covered by the one
predicted segment, with Jaccard index ``|A| / n``. It reads nothing of the reference.
"""

from __future__ import annotations

import numpy as np

from pipeline.segmenters.base import Segmenter


class ZeroSegmenter(Segmenter):
    """No change point: one segment over the whole series (TCPDBench's ``zero`` baseline).

    Attributes
    ----------
    boundaries_ : ndarray of int
        Always empty.
    """

    name = "zero"

    def __init__(self):
        pass

    def _fit(self, X, fps, *, reference=None):
        self.boundaries_ = np.zeros(0, dtype=np.int64)
