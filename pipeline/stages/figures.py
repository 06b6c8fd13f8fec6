"""Harness figures: segment timelines against the reference, similarity against tolerance and
against the settings of an ablation. Each is written atomically to a PNG and is readable at a glance:
labelled axes with units, a title, a legend."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection

from pipeline.plotting import plt, save_figure


def _frames_axis(ax, fps: float):
    """A frame axis on top of a seconds axis (the reference and the tolerances are in frames)."""
    sec = ax.secondary_xaxis("top", functions=(lambda s: s * fps, lambda f: f / fps))
    sec.set_xlabel("frame")
    return sec


def plot_timeline(reference, predicted, pairs, fps: float, title: str, path: Path, dpi: int = 120) -> Path:
    """Reference segments (top) and predicted segments (bottom) over time; matched pairs share a
    colour, are joined by a line from start to start and carry the same pair number (so a pair
    is never confused with another of the same colour when the palette repeats); unmatched ones
    are grey; short reference segments are hatched. Seconds below, frames on top."""
    fig, ax = plt.subplots(figsize=(14, 3.6))
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    ref_match = {int(i): k for k, (i, _) in enumerate(pairs)}
    pred_match = {int(j): k for k, (_, j) in enumerate(pairs)}
    cmap = plt.get_cmap("tab20")
    kept = {(int(s), int(e)) for s, e in zip(reference.kept.starts, reference.kept.ends)}
    kept_index = {se: i for i, se in enumerate(zip(reference.kept.starts.tolist(), reference.kept.ends.tolist()))}
    n_frames = reference.all.n_frames
    # A pair number is written inside a bar only where it fits (about 1/150 of the axis per digit).
    min_width = n_frames / 150.0

    # One collection per row and hatch, not one artist per bar: drawing time grows with the number
    # of artists, and an episode has a hundred segments or more.
    bars: dict[tuple[float, str | None], tuple[list, list]] = {}

    def bar(s, e, y, k, hatch=None):
        ranges, colours = bars.setdefault((y, hatch), ([], []))
        ranges.append((s / fps, (e - s) / fps))
        colours.append(cmap(k % 20) if k is not None else "0.85")
        if k is not None and (e - s) >= min_width * len(str(k + 1)):
            ax.text(0.5 * (s + e) / fps, y + 0.4, str(k + 1), ha="center", va="center", fontsize=5)

    for s, e in zip(reference.all.starts, reference.all.ends):
        k = ref_match.get(kept_index.get((int(s), int(e)), -1))
        bar(s, e, 1.1, k, hatch="///" if (int(s), int(e)) not in kept else None)
    for j, (s, e) in enumerate(zip(predicted.starts, predicted.ends)):
        bar(s, e, 0.1, pred_match.get(j))
    for (y, hatch), (ranges, colours) in bars.items():
        ax.broken_barh(ranges, (y, 0.8), facecolors=colours, edgecolors="k", linewidth=0.4, hatch=hatch)
    if len(pairs):
        ax.add_collection(LineCollection([[(predicted.starts[j] / fps, 0.9), (reference.kept.starts[i] / fps, 1.1)]
                                          for i, j in pairs], colors="k", linewidths=0.5))
    ax.set_yticks([0.5, 1.5], ["predicted", "reference"])
    ax.set_xlabel("time (s)")
    ax.set_xlim(0, n_frames / fps)
    _frames_axis(ax, fps)
    ax.set_title(title)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(facecolor=cmap(0), edgecolor="k", label="matched (same colour and number = pair)"),
                       Patch(facecolor="0.85", edgecolor="k", label="unmatched"),
                       Patch(facecolor="white", edgecolor="k", hatch="///", label="short reference (dropped)")],
              loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=3, frameon=False)
    return save_figure(fig, path, dpi)


def principal_scores(X, n_scores: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The first ``n_scores`` principal-component scores of ``X`` (n_frames, D), centred, and the
    share of variance each explains. The sign of each component is fixed so that its largest
    loading is positive, so the figure does not flip between runs or machines."""
    X = np.asarray(X, dtype=np.float64)
    Xc = X - X.mean(axis=0)
    u, sv, vt = np.linalg.svd(Xc, full_matrices=False)
    n = min(n_scores, len(sv))
    sign = np.sign(vt[np.arange(n), np.abs(vt[:n]).argmax(axis=1)])
    sign[sign == 0] = 1.0
    scores = u[:, :n] * sv[:n] * sign
    total = float(np.sum(sv ** 2)) or 1.0
    return scores, sv[:n] ** 2 / total


def plot_display(X, reference, predicted, fps: float, title: str, path: Path, *, n_scores: int = 3,
                 dpi: int = 120) -> Path:
    """The change-point display (after ruptures' ``display``): the motion over time, as its first
    ``n_scores`` principal-component scores (one panel each), the reference segments as
    alternating shaded bands and the predicted boundaries as dashed vertical lines. The motion is
    summarised by PCA of the episode itself, the same for every segmenter, so figures of two
    segmenters on one episode compare directly."""
    scores, share = principal_scores(X, n_scores)
    frames = np.arange(len(scores))
    fig, axes = plt.subplots(scores.shape[1], 1, figsize=(14, 1.9 * scores.shape[1] + 0.8), sharex=True,
                             squeeze=False, layout="constrained")
    axes = axes[:, 0]
    # The bands and the boundaries span each panel's height (x in frames, y in axes units); one
    # collection each, not one artist per segment, and left out of the autoscaling as axvspan
    # and axvline are.
    bands = [[(s, 0), (s, 1), (e, 1), (e, 0)] for s, e in zip(reference.all.starts, reference.all.ends)]
    band_colours = ["#4c72b0" if n % 2 else "#dd8452" for n in range(len(bands))]
    lines = [[(b, 0), (b, 1)] for b in predicted.boundaries]
    for k, ax in enumerate(axes):
        ax.add_collection(PolyCollection(bands, facecolors=band_colours, alpha=0.18, linewidths=0,
                                         transform=ax.get_xaxis_transform()), autolim=False)
        ax.plot(frames, scores[:, k], color="0.15", lw=0.8)
        ax.add_collection(LineCollection(lines, colors="k", linestyles="--", linewidths=0.7,
                                         transform=ax.get_xaxis_transform()), autolim=False)
        ax.set_ylabel(f"PC {k + 1}\n({100 * share[k]:.0f}% var.)")
        ax.grid(alpha=0.2)
    axes[-1].set_xlabel("frame")
    axes[-1].set_xlim(0, len(scores))
    sec = axes[0].secondary_xaxis("top", functions=(lambda f: f / fps, lambda s: s * fps))
    sec.set_xlabel("time (s)")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    axes[0].set_title(title)
    axes[-1].legend(handles=[Patch(facecolor="#dd8452", alpha=0.35, label="reference segments (alternating)"),
                             Line2D([], [], color="k", ls="--", lw=0.7, label="predicted boundaries")],
                    loc="upper center", bbox_to_anchor=(0.5, -0.45), ncol=2, frameon=False)
    return save_figure(fig, path, dpi)


#: Line styles and markers cycled together with the colours, so that curves which lie on top of
#: each other (the rules agree at most tolerances) stay apart, also in grey print.
_LINE_STYLES = ("-", "--", "-.", ":")
_MARKERS = ("o", "s", "^", "D", "v", "P")


def plot_similarity_vs_tolerance(curves: dict, path: Path, *, chosen: int | None = None,
                                 fps: float | None = None, paper: dict | None = None,
                                 title: str = "Similarity against matching tolerance", dpi: int = 120) -> Path:
    """One line per episode (or configuration): similarity (%) at each tolerance (frames).

    Each line has its own colour, line style and marker. Where a curve carries its chance level
    (``random_similarity_low|mean|high``), the random control's 95% band is shaded in the line's
    colour and its mean drawn thin. ``paper`` maps a curve's label to ``(similarity_percent,
    (tau_low, tau_high))``: the paper's value, drawn as a bar over the tolerance range the paper
    gives ("the averaged 3~4 frames") with a star at its middle.

    Matching rules often agree at most tolerances, so their lines lie on top of each other. When
    the curves carry a ``rule`` column and an episode has more than one rule, a second panel
    shows each rule's difference from that episode's first rule, where the rules part."""
    # The first curve of each episode, the base of its rules' differences.
    first: dict[str, tuple[str, object]] = {}
    with_rules = all("rule" in c and "episode" in c for c in curves.values())
    if with_rules:
        for label, c in curves.items():
            first.setdefault(str(c["episode"].iloc[0]), (label, c))
    several = with_rules and len(first) < len(curves)
    if several:
        fig, (ax, ax_diff) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, height_ratios=(3, 1.3),
                                          layout="constrained")
    else:
        fig, ax = plt.subplots(figsize=(7, 4.5))
    band_labelled = paper_labelled = False
    for i, (label, curve) in enumerate(curves.items()):
        style = dict(linestyle=_LINE_STYLES[i % len(_LINE_STYLES)],
                     marker=_MARKERS[(i // len(_LINE_STYLES)) % len(_MARKERS)] if len(curves) > 1 else "o",
                     markersize=5, markerfacecolor="none" if i % 2 else None)
        line, = ax.plot(curve["tolerance"], 100 * curve["similarity"], label=label, **style)
        if "random_similarity_mean" in curve and curve["random_similarity_mean"].notna().all():
            band = "chance: random splits, same count (mean, 95% band)" if not band_labelled else None
            ax.fill_between(curve["tolerance"], 100 * curve["random_similarity_low"],
                            100 * curve["random_similarity_high"], color=line.get_color(), alpha=0.12, linewidth=0)
            ax.plot(curve["tolerance"], 100 * curve["random_similarity_mean"], color=line.get_color(),
                    linestyle=(0, (1, 1)), linewidth=0.8, label=band)
            band_labelled = True
        if paper and label in paper:
            value, (lo, hi) = paper[label]
            ax.plot([lo, hi], [value, value], color="0.35", linewidth=4, solid_capstyle="butt",
                    label=None if paper_labelled else "paper, Fig. 13 (tau 3-4 frames)")
            ax.plot([(lo + hi) / 2], [value], marker="*", markersize=11, color=line.get_color(),
                    markeredgecolor="k", markeredgewidth=0.6, linestyle="none")
            paper_labelled = True
        if several:
            base_label, base = first[str(curve["episode"].iloc[0])]
            if label != base_label:
                diff = 100 * (curve["similarity"].to_numpy(float) - base["similarity"].to_numpy(float))
                ax_diff.plot(curve["tolerance"], diff, color=line.get_color(), **style)
    if chosen is not None:
        ax.axvline(chosen, color="0.5", linestyle="--", label=f"configured tolerance ({chosen} frames)")
    xlabel = "tolerance tau (frames" + (f"; 1 frame = {1000 / fps:.0f} ms at {fps:g} Hz)" if fps else ")")
    ax.set_ylabel("similarity (% of reference segments matched)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    ax.legend(fontsize="small", ncol=2 if len(curves) > 6 else 1)
    if several:
        ax_diff.axhline(0, color="k", linewidth=0.8)
        if chosen is not None:
            ax_diff.axvline(chosen, color="0.5", linestyle="--")
        base_rules = sorted({str(c["rule"].iloc[0]) for _, c in first.values()})
        ax_diff.set_ylabel(f"minus {base_rules[0] if len(base_rules) == 1 else 'first rule'}\n(points)")
        ax_diff.set_xlabel(xlabel)
        ax_diff.grid(alpha=0.3)
    else:
        ax.set_xlabel(xlabel)
    return save_figure(fig, path, dpi)


def plot_ablation(table, factors, path: Path, *, title: str = "", dpi: int = 120) -> Path:
    """The ablation figure: one column of panels per factor (``factors``: a list of
    ``(title, x label, [(setting, x), ...])``, as :func:`pipeline.stages.aggregate.ablation_factors`
    gives them; ``x`` a number, or None to place the factor's settings in order as categories),
    and per factor three rows: similarity (%) beside its chance level (the random control's mean,
    hollow markers), the lift over chance (points), and the segments predicted. Each episode of
    ``table`` (columns ``setting``, ``episode``, ``similarity``, ``random_similarity_mean``,
    ``similarity_lift``, ``n_segments``) is one colour and marker throughout. Points, joined only
    within a factor whose settings are numbers: settings of different factors are not on one axis."""
    rows = (("similarity", "similarity (% of reference\nsegments matched)", 100.0),
            ("similarity_lift", "lift over chance\n(points of similarity)", 100.0),
            ("n_segments", "segments predicted", 1.0))
    episodes = list(dict.fromkeys(table["episode"].astype(str)))
    colours = {ep: f"C{i % 10}" for i, ep in enumerate(episodes)}
    markers = {ep: _MARKERS[i % len(_MARKERS)] for i, ep in enumerate(episodes)}
    fig, axes = plt.subplots(len(rows), len(factors), figsize=(max(5.0, 4.2 * len(factors)), 8.4), squeeze=False,
                             sharey="row", layout="constrained")
    for col, (name, xlabel, settings) in enumerate(factors):
        numeric = all(x is not None for _, x in settings)
        where = {s: (x if numeric else i) for i, (s, x) in enumerate(settings)}
        for row, (metric, ylabel, scale) in enumerate(rows):
            ax = axes[row, col]
            for ep in episodes:
                sub = table[(table["episode"].astype(str) == ep) & table["setting"].isin(where)]
                sub = sub.assign(_x=sub["setting"].map(where)).sort_values("_x")
                if sub.empty or metric not in sub:
                    continue
                style = dict(color=colours[ep], marker=markers[ep], linestyle="-" if numeric else "none",
                             linewidth=0.8)
                ax.plot(sub["_x"], scale * sub[metric].to_numpy(dtype=float), label=ep, **style)
                if metric == "similarity" and "random_similarity_mean" in sub:
                    ax.plot(sub["_x"], scale * sub["random_similarity_mean"].to_numpy(dtype=float),
                            **{**style, "linestyle": ":" if numeric else "none"}, markerfacecolor="none",
                            label=f"{ep}: chance (random mean)")
            if metric == "similarity_lift":
                ax.axhline(0, color="k", linewidth=0.8)
            if not numeric:
                ax.set_xticks(range(len(settings)), [s for s, _ in settings], rotation=45, ha="right")
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabel)
            if row == 0:
                ax.set_title(name)
            if row == len(rows) - 1:
                ax.set_xlabel(xlabel)
    axes[0, -1].legend(title="episode", fontsize="small")
    fig.suptitle(title)
    return save_figure(fig, path, dpi)
