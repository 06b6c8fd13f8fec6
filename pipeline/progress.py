"""Progress bars: the runner's episode bar (:func:`episode_bar`) and the bars inside a fit (the
BIC sweep's D' done / total, elapsed, estimate).

A bar is shown only where someone watches: when the run's ``progress`` setting is on and
standard error is a terminal, or when asked with the environment variable
``TUMBENCH_PROGRESS=1`` (e.g. under a tool that records a terminal session);
``TUMBENCH_PROGRESS=0`` turns it off. A CI log (no terminal) gets no bar lines.

The runner calls :func:`configure` before it starts fitting; the fit's child process inherits
the setting through ``fork``. While a bar is shown, log records go through ``tqdm.write`` so a
log line does not break it (tqdm's ``logging_redirect_tqdm``).
"""

from __future__ import annotations

import contextlib
import os
import sys

_state = {"requested": True, "position": None}

_ON = ("1", "true", "yes", "on")
_OFF = ("0", "false", "no", "off")


def configure(requested: bool = True, *, nested: bool = False) -> None:
    """Set whether the run wants progress bars, and whether a bar of its own (the runner's
    episode bar) occupies the first line, so inner bars go on the line below it."""
    _state["requested"] = bool(requested)
    _state["position"] = 1 if nested else None


def enabled() -> bool:
    """Whether inner progress bars are shown now (see the module docstring)."""
    forced = os.environ.get("TUMBENCH_PROGRESS", "").strip().lower()
    if forced in _OFF:
        return False
    if not _state["requested"]:
        return False
    if forced in _ON:
        return True
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stream
        return False


class _NoBar:
    def update(self, n=1):
        pass

    def set_postfix_str(self, s=""):
        pass

    def close(self):
        pass


class EpisodeBar:
    """The runner's bar over its (setting, episode) items; see :func:`episode_bar`."""

    def __init__(self, bar):
        self._bar = bar

    def show(self, text: str) -> None:
        """Name the item being worked on."""
        self._bar.set_postfix_str(text)

    def done(self, record: dict) -> None:
        """Count one finished item. A ``labels_only`` record (an episode without motion: nothing
        was fitted, it took no time) leaves the total instead, so the rate and the estimate of
        the time left are those of the episodes that are worked on."""
        if record.get("status") == "labels_only" and getattr(self._bar, "total", None):
            self._bar.total -= 1
            self._bar.refresh()
        else:
            self._bar.update(1)

    def close(self) -> None:
        self._bar.close()


def episode_bar(total: int, desc: str) -> EpisodeBar:
    """The runner's bar over ``total`` items, shown only where :func:`enabled` says so (no bar
    frames in a log file or a pipe); call :func:`configure` first."""
    if not enabled():
        return EpisodeBar(_NoBar())
    from tqdm.auto import tqdm

    return EpisodeBar(tqdm(total=total, desc=desc, unit="episode", file=sys.stderr, dynamic_ncols=True))


@contextlib.contextmanager
def sweep_progress(total: int, desc: str):
    """A bar over ``total`` steps (a no-op object when :func:`enabled` is false)."""
    if not enabled() or total <= 1:
        yield _NoBar()
        return
    from tqdm.auto import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    with logging_redirect_tqdm(), tqdm(total=total, desc=desc, unit="D'", leave=False, file=sys.stderr,
                                       position=_state["position"], dynamic_ncols=True) as bar:
        yield bar


def log_above_bars():
    """While the run shows bars, log records are written above them (``tqdm.write``) instead of
    through the middle of one; otherwise nothing changes."""
    if not _state["requested"]:
        return contextlib.nullcontext()
    from tqdm.contrib.logging import logging_redirect_tqdm

    return logging_redirect_tqdm()
