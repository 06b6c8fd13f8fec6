"""Figures a researcher opens: the change-point display, the timeline, the GMM over time.

Each test checks what the figure is for (what is drawn, where, at which resolution), on small
synthetic data so that it runs in well under a second per figure.
"""

from __future__ import annotations

import struct

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from evaluation.segments import Segments, reference_segments  # noqa: E402
from pipeline.gmm import plots  # noqa: E402
from pipeline.segmenters.pca_bic_gmm import PcaBicGmmSegmenter  # noqa: E402
from pipeline.plotting import plt  # noqa: E402
from pipeline.stages import figures  # noqa: E402


def png_size(path) -> tuple[int, int]:
    """Width and height of a PNG, from its IHDR chunk."""
    head = open(path, "rb").read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def toy_episode(n=300, seed=0):
    rng = np.random.default_rng(seed)
    cuts = [0, 60, 140, 220, n]
    vel = rng.normal(size=(len(cuts) - 1, 5)) * 3
    steps = np.concatenate([np.repeat(vel[i][None], cuts[i + 1] - cuts[i], axis=0) for i in range(len(vel))])
    X = np.cumsum(steps, axis=0) + rng.normal(scale=0.05, size=(n, 5))
    labels = pd.DataFrame({"trunk": np.repeat(["a", "b", "a", "b"], np.diff(cuts))})
    return X, reference_segments(labels, streams="trunk", min_length=3)


@pytest.fixture(scope="module")
def fitted():
    X, _ = toy_episode()
    return PcaBicGmmSegmenter(k_max=8, n_jobs=1).fit(X, 25.0)


def test_principal_scores_are_centred_ordered_and_sign_fixed():
    X, _ = toy_episode()
    scores, share = figures.principal_scores(X, 3)
    assert scores.shape == (len(X), 3)
    np.testing.assert_allclose(scores.mean(axis=0), 0, atol=1e-9)
    assert np.all(np.diff(share) <= 0) and 0 < share.sum() <= 1
    # Flipping the data's axes must not flip the figure: the sign is fixed by the loadings.
    flipped, _ = figures.principal_scores(-X, 3)
    np.testing.assert_allclose(np.abs(flipped), np.abs(scores), atol=1e-8)
    again, _ = figures.principal_scores(X.copy(), 3)
    np.testing.assert_array_equal(again, scores)


def test_display_draws_reference_bands_and_predicted_boundaries(tmp_path, monkeypatch):
    X, ref = toy_episode()
    pred = Segments.from_boundaries([58, 150, 221], len(X))
    seen = {}
    real_save = figures.save_figure

    def spy(fig, path, dpi=120):
        ax = fig.axes[0]
        seen["bands"] = [p.get_extents().intervalx for c in ax.collections if isinstance(c, PolyCollection)
                         for p in c.get_paths()]
        seen["lines"] = [seg for c in ax.collections if isinstance(c, LineCollection) for seg in c.get_segments()]
        seen["ylim"] = ax.get_ylim()
        seen["n_panels"] = sum(1 for a in fig.axes if a.get_ylabel().startswith("PC"))
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save_figure", spy)
    path = figures.plot_display(X, ref, pred, 25.0, "toy", tmp_path / "display.png", n_scores=2, dpi=50)
    assert path.exists() and png_size(path)[0] > 0
    assert seen["n_panels"] == 2
    # One shaded band per reference segment, over its frames; one dashed line per boundary;
    # both span the panel's height (axes units) and leave its y range to the scores.
    assert [tuple(b) for b in seen["bands"]] == list(zip(ref.all.starts.tolist(), ref.all.ends.tolist()))
    assert sorted(seg[0][0] for seg in seen["lines"]) == [58, 150, 221]
    assert all(seg[0][1] == 0 and seg[1][1] == 1 for seg in seen["lines"])
    scores, _ = figures.principal_scores(X, 2)
    assert seen["ylim"][0] < scores[:, 0].min() and seen["ylim"][1] > scores[:, 0].max()
    assert seen["ylim"][1] - seen["ylim"][0] < 1.2 * np.ptp(scores[:, 0])


def test_dpi_is_honoured_by_every_figure(tmp_path, fitted):
    X, ref = toy_episode()
    pred = fitted.segments_
    sizes = {}
    for dpi in (40, 80):
        d = tmp_path / str(dpi)
        out = [figures.plot_display(X, ref, pred, 25.0, "t", d / "display.png", dpi=dpi),
               figures.plot_timeline(ref, pred, [[0, 0]], 25.0, "t", d / "timeline.png", dpi),
               plots.plot_gmm_time(fitted, d / "gmm_time.png", dpi=dpi),
               plots.plot_bic_sweep(fitted, d / "bic_sweep.png", dpi=dpi),
               plots.plot_bic_curve(fitted, d / "bic_curve.png", dpi=dpi),
               plots.plot_reorganisation(fitted, [1, 0], d / "reorg.png", dpi=dpi)]
        sizes[dpi] = [png_size(p)[0] for p in out]
    for small, large in zip(sizes[40], sizes[80]):
        assert 1.8 < large / small < 2.2, sizes                # twice the dpi, twice the pixels


def test_zoom_windows_lie_inside_the_episode_and_have_the_asked_width():
    wins = plots.zoom_windows(1241, 25.0, n_windows=2, seconds=4.0)
    assert wins == [(364, 464), (777, 877)]
    assert plots.zoom_windows(50, 25.0, n_windows=3, seconds=4.0) == [(0, 50)] * 3   # shorter than a window
    for lo, hi in plots.zoom_windows(1000, 10.0, n_windows=4, seconds=7.3):
        assert 0 <= lo < hi <= 1000 and hi - lo == 73


def test_gmm_time_has_an_overview_and_zoomed_windows(tmp_path, fitted, monkeypatch):
    seen = {}
    real_save = plots.save_figure

    def spy(fig, path, dpi=120):
        seen["titles"] = [a.get_title() for a in fig.axes]
        seen["xlims"] = [a.get_xlim() for a in fig.axes if a.get_title().startswith("window")]
        seen["seconds_axes"] = sum(1 for a in fig.axes for c in a.child_axes if c.get_xlabel() == "time (s)")
        return real_save(fig, path, dpi)

    monkeypatch.setattr(plots, "save_figure", spy)
    plots.plot_gmm_time(fitted, tmp_path / "g.png", n_windows=2, window_s=2.0)
    windows = [t for t in seen["titles"] if t.startswith("window")]
    assert len(windows) == 2
    for lo, hi in seen["xlims"]:
        assert 0 < hi - lo <= 2.0 * 25                         # a 2-second window, in frames
    assert seen["seconds_axes"] >= 1                           # seconds above the frame axis


def test_timeline_has_a_frame_axis_and_numbers_each_pair(tmp_path, monkeypatch):
    X, ref = toy_episode()
    pred = Segments.from_boundaries([58, 150, 221], len(X))
    seen = {}
    real_save = figures.save_figure

    def spy(fig, path, dpi=120):
        seen["axis_labels"] = [a.get_xlabel() for a in fig.axes] + [c.get_xlabel() for c in fig.axes[0].child_axes]
        seen["texts"] = [t.get_text() for t in fig.axes[0].texts]
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save_figure", spy)
    figures.plot_timeline(ref, pred, [[0, 0], [1, 1], [3, 3]], 25.0, "t", tmp_path / "t.png", 40)
    assert "frame" in seen["axis_labels"] and "time (s)" in seen["axis_labels"]
    # Pair k carries the number k+1 in both its reference and its predicted bar.
    assert sorted(seen["texts"]) == ["1", "1", "2", "2", "3", "3"]


def test_feature_names_are_kept_from_a_dataframe():
    X, _ = toy_episode()
    frame = pd.DataFrame(X, columns=[f"J{i}X" for i in range(X.shape[1])])
    seg = PcaBicGmmSegmenter(k_max=4, n_jobs=1).fit(frame, 25.0)
    assert list(seg.feature_names_in_) == list(frame.columns)
    assert not hasattr(PcaBicGmmSegmenter(k_max=4, n_jobs=1).fit(X, 25.0), "feature_names_in_")


def _curve(episode, sims, chance=None):
    tau = np.arange(len(sims))
    frame = pd.DataFrame({"episode": episode, "tolerance": tau, "similarity": sims})
    if chance is not None:
        frame["random_similarity_mean"] = chance
        frame["random_similarity_low"] = np.asarray(chance) - 0.02
        frame["random_similarity_high"] = np.asarray(chance) + 0.02
    return frame


def test_tolerance_figure_keeps_overlapping_rules_apart_and_marks_the_paper(tmp_path, monkeypatch):
    seen = {}
    real_save = figures.save_figure

    def spy(fig, path, dpi=120):
        ax = fig.axes[0]
        seen["lines"] = {ln.get_label(): (ln.get_linestyle(), ln.get_marker()) for ln in ax.lines}
        seen["legend"] = [t.get_text() for t in ax.get_legend().get_texts()]
        seen["paper_bars"] = [ln.get_xydata().tolist() for ln in ax.lines if ln.get_linewidth() == 4]
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save_figure", spy)
    same = [0.1, 0.3, 0.5, 0.6, 0.7]                       # two rules that agree everywhere
    curves = {"0-0 (optimal)": _curve("0-0", same, [0.05] * 5), "0-0 (greedy_reference)": _curve("0-0", same)}
    figures.plot_similarity_vs_tolerance(curves, tmp_path / "t.png", chosen=4,
                                         paper={"0-0 (optimal)": (90.54, (3, 4))})
    styles = [seen["lines"][k] for k in curves]
    assert styles[0] != styles[1]                           # distinct style, not only colour
    assert seen["paper_bars"] == [[[3.0, 90.54], [4.0, 90.54]]]  # over the paper's tau range
    assert "paper, Fig. 13 (tau 3-4 frames)" in seen["legend"]
    assert any(t.startswith("chance") for t in seen["legend"])


def test_paper_marks_only_for_tum_kitchen_episodes_of_fig13():
    from pipeline.stages.report import paper_marks

    curves = {"0-0": _curve("0-0", [0.2]), "0-1": _curve("0-1", [0.2]), "x": _curve("0-2", [0.2])}
    records = [{"dataset": "tum_kitchen", "episode": "0-0"}, {"dataset": "tum_kitchen", "episode": "0-1"},
               {"dataset": "mocap6", "episode": "0-2"}]
    marks = paper_marks(curves, records)
    assert marks == {"0-0": (pytest.approx(90.54), (3, 4))}  # 0-1 not in Fig. 13; 0-2 here is not TUM


def test_ablation_figure_has_a_column_per_factor_with_the_lift_beside_the_similarity(tmp_path, monkeypatch):
    """One column of panels per factor (similarity beside chance, lift, segments), fractions in
    percent, each factor's settings on an axis of their own: no line joins unrelated settings,
    and settings that are not numbers are points only."""
    seen = {}

    def spy(fig, path, dpi=120):
        seen["shape"] = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
        seen["titles"] = [ax.get_title() for ax in fig.axes[:2]]
        seen["rows"] = [fig.axes[k].get_ylabel() for k in (0, 2, 4)]
        seen["sim"] = [(ln.get_xdata().tolist(), ln.get_ydata().tolist(), ln.get_linestyle()) for ln in fig.axes[0].lines]
        seen["lift"] = [list(map(float, ln.get_ydata())) for ln in fig.axes[2].lines if ln.get_label() == "0-0"]
        seen["other"] = [ln.get_linestyle() for ln in fig.axes[1].lines]
        plt.close(fig)  # the Figure is what is checked: no PNG is rendered
        return path

    monkeypatch.setattr(figures, "save_figure", spy)
    table = pd.DataFrame({"setting": ["lower_0.80", "lower_0.90", "fixed", "default"], "episode": "0-0",
                          "similarity": [0.25, 0.5, 0.1, 0.2], "random_similarity_mean": [0.1, 0.2, 0.1, 0.1],
                          "similarity_lift": [0.15, 0.3, 0.0, 0.1], "n_segments": [40, 47, 30, 20]})
    factors = [("lower bound", "lower bound", [("lower_0.80", 0.8), ("lower_0.90", 0.9)]),
               ("other settings", "setting", [("fixed", None), ("default", None)])]
    figures.plot_ablation(table, factors, tmp_path / "a.png")
    assert seen["shape"] == (3, 2) and seen["titles"] == ["lower bound", "other settings"]
    assert seen["rows"][0].startswith("similarity") and seen["rows"][1].startswith("lift")
    assert seen["sim"][0][:2] == ([0.8, 0.9], [25.0, 50.0]) and seen["sim"][1][1] == [10.0, 20.0]  # ours, chance
    assert seen["lift"] == [[15.0, 30.0]]
    assert set(seen["other"]) == {"None"}                    # categories: points, no line between them


def test_rank_chart_bars_grow_with_the_lift_in_rank_order(tmp_path, monkeypatch):
    """In the rank chart a longer bar is better: it is the lift over chance (points), the
    segmenters top to bottom in their order of mean rank, each rank written by its name."""
    from pipeline.stages import aggregate

    seen = {}

    def spy(fig, path, dpi=120):
        ax = fig.axes[0]
        seen["widths"] = [round(p.get_width(), 6) for p in ax.patches]
        seen["labels"] = [t.get_text() for t in ax.get_yticklabels()]
        plt.close(fig)
        return path

    monkeypatch.setattr(aggregate, "save_figure", spy)
    board = pd.DataFrame({"dataset": "d", "segmenter": ["a", "uniform", "b"], "mean_rank": [1.0, 2.5, 2.5],
                          "similarity": [0.6, 0.3, 0.2], "random_similarity_mean": [0.1, 0.2, 0.3],
                          "similarity_lift": [0.5, 0.1, -0.1], "episodes": 2, "oracle": [False, True, False]})
    aggregate.plot_ranks(board, tmp_path / "ranks.png")
    assert seen["widths"] == [50.0, 10.0, -10.0]
    assert seen["labels"] == ["a  (rank 1.0)", "uniform (oracle)  (rank 2.5)", "b  (rank 2.5)"]


def test_tolerance_figure_shows_where_the_rules_part_in_a_second_panel(tmp_path, monkeypatch):
    seen = {}
    real_save = figures.save_figure

    def spy(fig, path, dpi=120):
        seen["n_axes"] = len(fig.axes)
        if len(fig.axes) > 1:
            seen["diff"] = [ln.get_ydata().tolist() for ln in fig.axes[1].lines if len(ln.get_ydata()) == 3]
            seen["ylabel"] = fig.axes[1].get_ylabel()
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save_figure", spy)
    opt = _curve("0-0", [0.1, 0.2, 0.3]).assign(rule="optimal")
    loose = _curve("0-0", [0.1, 0.2, 0.35]).assign(rule="many_to_one")
    figures.plot_similarity_vs_tolerance({"0-0 (optimal)": opt, "0-0 (many_to_one)": loose}, tmp_path / "t.png")
    assert seen["n_axes"] == 2 and seen["ylabel"].startswith("minus optimal")
    assert seen["diff"] == [[0.0, 0.0, pytest.approx(5.0)]]
    seen.clear()
    figures.plot_similarity_vs_tolerance({"0-0 (optimal)": opt}, tmp_path / "one.png")
    assert seen["n_axes"] == 1                          # one rule: nothing to tell apart
