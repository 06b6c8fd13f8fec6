"""A writer of the fit store in a process of its own (test_fit_store.py's concurrency test).

A module of its own, importing only the store and numpy: a ``spawn`` child imports the module of
its target, and the test module's imports (the segmenters, the test helpers) would cost each
child about 1.5 s of CPU more than this one's.
"""

from __future__ import annotations

import numpy as np

from pipeline.gmm.fit_store import FitStore


def hammer(root, key, fit, rounds, out):
    """Write ``fit`` under ``key`` and read it back ``rounds`` times; put on ``out`` how many reads
    found an entry, or ``"torn read"`` at the first entry that is not ``fit`` whole."""
    store = FitStore(root)
    seen = 0
    for _ in range(rounds):
        store.put(key, fit)
        got = store.get(key)
        if got is not None:
            if not (np.array_equal(got.means, fit.means) and np.array_equal(got.covariances, fit.covariances)
                    and got.log_likelihood == fit.log_likelihood):
                out.put("torn read")
                return
            seen += 1
    out.put(seen)
