"""Figures of a fitted PcaBicGmmSegmenter, after the paper's Fig. 4/11, 5, 7/12 and 14.

Every function takes a fitted segmenter and either a matplotlib Axes (it draws there and returns
it) or a path (it writes a PNG atomically: a temporary name in the same folder, then
``os.replace``, and returns the path). Time axes are in frames (and seconds on a twin axis where
the frame rate is known).
"""

from __future__ import annotations


import matplotlib
import numpy as np
from matplotlib.patches import Ellipse

from pipeline.plotting import plt, save_figure

def _draw(ax_or_path, draw, *, nrows=1, figsize=(7, 4), dpi=120, **gridspec):
    """Run ``draw(axes)`` on the given Axes or on a new figure saved to the given path at ``dpi``."""
    if isinstance(ax_or_path, matplotlib.axes.Axes):
        draw([ax_or_path] * nrows if nrows > 1 else [ax_or_path])
        return ax_or_path
    fig, axes = plt.subplots(nrows, 1, figsize=figsize, squeeze=False, gridspec_kw=gridspec or None,
                             layout="constrained")
    draw(list(axes[:, 0]))
    return save_figure(fig, ax_or_path, dpi)


def plot_bic_sweep(segmenter, ax_or_path, *, dpi=120):
    """BIC-optimal K against D' (paper Fig. 4/11), with the K cap of every D' and the selection."""
    s = segmenter.sweep_summary_

    def draw(axes):
        ax = axes[0]
        ax.plot(s["n_dims"], s["best_K"], "o-", ms=3, label="BIC-optimal K")
        ax.plot(s["n_dims"], s["k_max"], "--", color="grey", lw=1, label="K cap floor(N/(D'+2))")
        ax.plot([segmenter.n_dims_], [segmenter.n_components_], "r*", ms=12,
                label=f"selected: D'={segmenter.n_dims_}, K={segmenter.n_components_}")
        ax.set_xlabel("PCA dimensions D'")
        ax.set_ylabel("number of Gaussians K")
        ax.set_title("BIC-optimal number of Gaussians per PCA dimension")
        ax.legend()

    return _draw(ax_or_path, draw, dpi=dpi)


def plot_bic_curve(segmenter, ax_or_path, n_dims=None, *, dpi=120):
    """BIC against K for one D' (default: the selected one) — paper Fig. 5."""
    d = segmenter.n_dims_ if n_dims is None else int(n_dims)
    rows = segmenter.sweep_[segmenter.sweep_["n_dims"] == d].sort_values("K")
    if rows.empty:
        raise ValueError(f"D'={d} was not swept; swept: {sorted(segmenter.sweep_['n_dims'].unique())}")
    best = rows[rows["bic_optimal"]]

    def draw(axes):
        ax = axes[0]
        ax.plot(rows["K"], rows["bic"], ".-", label="BIC of the K tried")
        ax.plot(best["K"], best["bic"], "r*", ms=12, label=f"BIC-optimal K={int(best['K'].iloc[0])}")
        ax.set_xlabel("number of Gaussians K")
        ax.set_ylabel("BIC = -2 log L + n_p log N")
        ax.set_title(f"BIC against K at D'={d}")
        ax.legend()

    return _draw(ax_or_path, draw, dpi=dpi)


def _seconds_axis(ax, fps):
    """A seconds axis on top of a frame axis (frames are the x unit of every panel)."""
    if fps:
        sec = ax.secondary_xaxis("top", functions=(lambda f: f / fps, lambda s: s * fps))
        sec.set_xlabel("time (s)")
    return ax


def _time_axis_label(segmenter):
    return f"time t (frames, {segmenter.fps_:g} per second)"


def zoom_windows(n_frames: int, fps: float, n_windows: int = 2, seconds: float = 4.0) -> list[tuple[int, int]]:
    """Frame ranges ``[lo, hi)`` of ``n_windows`` zoomed windows of ``seconds`` each, spread
    evenly over the episode (centred at 1/(n+1), 2/(n+1), ... of its length), so that an ellipse,
    an h_i(t) crossing and a segmentation point are wide enough to be seen."""
    width = min(n_frames, max(2, int(round(seconds * (fps or 25.0)))))
    windows = []
    for k in range(1, n_windows + 1):
        centre = int(round(k * n_frames / (n_windows + 1)))
        lo = min(max(0, centre - width // 2), n_frames - width)
        windows.append((lo, lo + width))
    return windows


def _draw_ellipses(ax, gmm, dim, lo=None, hi=None, *, filled=True):
    """2-sigma ellipses of every Gaussian in the plane (t, Psi'_dim) whose time mean lies in
    ``[lo, hi)`` (all when unbounded): an outline in the Gaussian's colour, so that neighbouring
    ellipses stay distinguishable, with a light fill."""
    for i in range(gmm.n_components):
        mt = gmm.means[i, 0]
        if lo is not None and not (lo <= mt < hi):
            continue
        cov = gmm.covariances[i][np.ix_([0, dim], [0, dim])]
        vals, vecs = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
        colour = f"C{i % 10}"
        face = matplotlib.colors.to_rgba(colour, 0.2) if filled else "none"
        ax.add_patch(Ellipse(gmm.means[i, [0, dim]], 4 * np.sqrt(max(vals[1], 0)), 4 * np.sqrt(max(vals[0], 0)),
                             angle=angle, facecolor=face, edgecolor=colour, linewidth=1.0))


def plot_gmm_time(segmenter, ax_or_path, dim=1, *, n_windows=2, window_s=4.0, dpi=120):
    """GMM over time and h_i(t) with the segmentation points (paper Fig. 7/12).

    On a path: an overview of the whole episode (the Gaussians' 2-sigma ellipses over the motion
    in the plane (t, Psi'_dim), then h_i(t) of every Gaussian, the zoomed windows shaded) and
    ``n_windows`` zoomed windows of ``window_s`` seconds below it. With hundreds of Gaussians
    the overview is dense; in a window a few seconds wide each ellipse, each crossing of two
    h_i(t) curves and each segmentation point (dashed) can be told apart. On an Axes: the h_i(t)
    overview only.
    """
    gmm, psi = segmenter.gmm_, segmenter.psi_
    t = psi[:, 0]
    h = segmenter.responsibilities_
    points = np.asarray(segmenter.segmentation_points_, dtype=float)
    fps = getattr(segmenter, "fps_", None)
    windows = zoom_windows(len(t), fps, n_windows, window_s)

    def draw_h(ax, lo=None, hi=None):
        sel = slice(None) if lo is None else slice(lo, hi)
        if lo is None:
            ax.plot(t, h, lw=0.6)
        else:  # only the Gaussians that matter inside the window, each in its ellipse's colour
            for i in np.flatnonzero(h[sel].max(axis=0) > 0.01):
                ax.plot(t[sel], h[sel, i], lw=1.2, color=f"C{i % 10}")
        shown = points if lo is None else points[(points >= lo) & (points < hi)]
        for c in shown:
            ax.axvline(c, color="k", lw=0.5 if lo is None else 0.9, ls="--", alpha=0.6)
        ax.set_ylabel("h_i(t)")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(_time_axis_label(segmenter))
        if lo is not None:
            ax.set_xlim(lo, hi - 1)

    def draw_gmm(ax, lo=None, hi=None):
        sel = slice(None) if lo is None else slice(lo, hi)
        ax.plot(t[sel], psi[sel, dim], color="0.2", lw=0.9, label=f"motion, Psi'_{dim}")
        _draw_ellipses(ax, gmm, dim, lo, hi)
        ax.set_ylabel(f"Psi'_{dim} (input units)")
        if lo is not None:
            ax.set_xlim(lo, hi - 1)
            pad = 0.15 * (np.ptp(psi[sel, dim]) or 1.0)
            ax.set_ylim(psi[sel, dim].min() - pad, psi[sel, dim].max() + pad)
            for c in points[(points >= lo) & (points < hi)]:
                ax.axvline(c, color="k", lw=0.9, ls="--", alpha=0.6)

    if isinstance(ax_or_path, matplotlib.axes.Axes):
        draw_h(ax_or_path)
        ax_or_path.set_title(f"{gmm.n_components} Gaussians, {len(points)} segmentation points")
        return ax_or_path

    n_win = len(windows)
    fig = plt.figure(figsize=(max(10, 5 * n_win), 11), layout="constrained")
    grid = fig.add_gridspec(4, n_win, height_ratios=[1.2, 0.8, 1.2, 0.8])
    over_gmm = fig.add_subplot(grid[0, :])
    over_h = fig.add_subplot(grid[1, :], sharex=over_gmm)
    draw_gmm(over_gmm)
    over_gmm.set_title(f"GMM over [t, Psi'] (D'={segmenter.n_dims_}, K={gmm.n_components}): 2-sigma ellipses; "
                       f"{len(points)} segmentation points, {segmenter.n_never_dominant_} Gaussians never dominant")
    over_gmm.legend(loc="upper right")
    _seconds_axis(over_gmm, fps)
    draw_h(over_h)
    for k, (lo, hi) in enumerate(windows):
        for ax in (over_gmm, over_h):
            ax.axvspan(lo, hi - 1, color="gold", alpha=0.25, lw=0)
        over_h.text(0.5 * (lo + hi), 1.0, f"window {k + 1}", ha="center", va="bottom", fontsize=8)
        top = fig.add_subplot(grid[2, k])
        bottom = fig.add_subplot(grid[3, k], sharex=top)
        draw_gmm(top, lo, hi)
        top.set_title(f"window {k + 1}: frames {lo}-{hi - 1}" + (f" ({lo / fps:.1f}-{(hi - 1) / fps:.1f} s)" if fps else ""))
        _seconds_axis(top, fps)
        draw_h(bottom, lo, hi)
    return save_figure(fig, ax_or_path, dpi)


def plot_reorganisation(segmenter, skill_sequence, ax_or_path, variables=(0, 1, 2), *, dpi=120):
    """A reorganised skill sequence and its regenerated trajectories (paper Fig. 14).

    Top: the sequence of basis skills on the new time axis. Below: GMR mean +- 1 standard
    deviation of the chosen original variables (column indices of the input).
    """
    reorg = segmenter.reorganise(skill_sequence)
    mean_x, std_x = reorg.trajectory()
    t = np.arange(reorg.n_frames)
    names = getattr(segmenter, "feature_names_in_", None)  # set when fit on a named DataFrame

    def draw(axes):
        top, bottom = axes[0], axes[1]
        for j, row in reorg.timeline.iterrows():
            top.broken_barh([(row["start"], row["end"] - row["start"])], (0, 1),
                            color=f"C{int(row['skill']) % 10}", edgecolor="white")
            top.text(0.5 * (row["start"] + row["end"]), 0.5, str(int(row["skill"])), ha="center", va="center", fontsize=7)
        top.set_yticks([])
        top.set_xlim(0, reorg.n_frames)
        top.set_ylabel("skill")
        top.set_title(f"reorganised sequence of {len(reorg.timeline)} basis skills (index of each skill)")
        for v in variables:
            label = names[v] if names is not None else f"variable {v}"
            line, = bottom.plot(t, mean_x[:, v], label=label)
            bottom.fill_between(t, mean_x[:, v] - std_x[:, v], mean_x[:, v] + std_x[:, v],
                                color=line.get_color(), alpha=0.25)
        bottom.set_xlim(0, reorg.n_frames)
        bottom.set_xlabel("time on the new axis (frames)")
        bottom.set_ylabel("regenerated value (input units)")
        bottom.legend(title="GMR mean +- 1 sd")

    return _draw(ax_or_path, draw, nrows=2, figsize=(10, 5), dpi=dpi, height_ratios=[1, 4])
