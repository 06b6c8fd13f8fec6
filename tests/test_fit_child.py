"""How the fitting child's death is reported: by the signal that ended it, by name."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from pipeline.stages.segment import FitError, fit_with_timeout


class _Signals:
    """A segmenter that sends ``signum`` to its own process while fitting (as ``kill`` would)."""

    def __init__(self, signum: int):
        self.signum = signum

    def fit(self, X, fps, *, reference=None):
        os.kill(os.getpid(), self.signum)
        signal.pause()  # wait for the signal's action, if it did not already end the process


@pytest.mark.parametrize("signum, said", [
    (signal.SIGTERM, "killed by SIGTERM"),
    (signal.SIGKILL, "killed by SIGKILL"),
])
def test_a_fitting_child_ended_by_a_signal_is_reported_by_its_name(signum, said):
    with pytest.raises(FitError) as err:
        fit_with_timeout(_Signals(signum), np.zeros((10, 2)), 10.0, None, timeout_s=60)
    assert said in str(err.value) and "exited with code" not in str(err.value), str(err.value)
