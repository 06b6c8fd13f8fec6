"""Default, held-out and oracle selection (evaluation.tuning), the search space's settings
(pipeline.search_space), ranks and the Nemenyi critical difference: properties on random tables,
and a brute-force cross-check of the selection."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evaluation.tuning import mean_ranks, nemenyi_critical_difference, select, three_way
from pipeline.search_space import expand_values, grid_settings, select_settings, setting_id

#: Values from a small set, so that ties (the rule that breaks them is under test) are common.
VALUES = st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0, math.nan])


def tables(min_episodes=1):
    return st.tuples(st.integers(min_episodes, 5), st.integers(1, 5)).flatmap(
        lambda shape: arrays(float, shape, elements=VALUES))


def _brute_force(v: np.ndarray, higher: bool):
    """The selection as the module docstring states it, written out with plain loops."""
    worst = -math.inf

    def score(x):
        return worst if math.isnan(x) else (x if higher else -x)

    n, k = v.shape
    oracle, held = [], []
    for e in range(n):
        best = max(range(k), key=lambda j: (score(v[e, j]), -j))  # the first of the best
        oracle.append(math.nan if score(v[e, best]) == worst else v[e, best])
        if n == 1:
            held.append(math.nan)
            continue
        means = [sum(score(v[o, j]) for o in range(n) if o != e) / (n - 1) for j in range(k)]
        chosen = max(range(k), key=lambda j: (means[j], -j))
        held.append(v[e, chosen])
    return np.array(oracle), np.array(held)


@settings(max_examples=150, deadline=None)
@given(tables(), st.booleans())
def test_the_selection_is_the_stated_rule_and_keeps_its_order(v, higher):
    """Brute force agrees; held out never beats the oracle; the oracle is at least the default."""
    out = select(v, higher)
    oracle, held = _brute_force(v, higher)
    np.testing.assert_array_equal(out["oracle"], oracle)
    np.testing.assert_array_equal(out["held_out"], held)
    np.testing.assert_array_equal(out["default"], v[:, 0])
    better_or_equal = (lambda a, b: a >= b) if higher else (lambda a, b: a <= b)
    for e in range(v.shape[0]):
        if not math.isnan(out["held_out"][e]):
            assert better_or_equal(out["oracle"][e], out["held_out"][e])
        if not math.isnan(out["default"][e]):
            assert better_or_equal(out["oracle"][e], out["default"][e])


@settings(max_examples=50, deadline=None)
@given(arrays(float, st.tuples(st.integers(2, 5), st.just(1)), elements=VALUES.filter(lambda x: not math.isnan(x))),
       st.booleans())
def test_a_one_setting_space_gives_default_held_out_and_oracle_alike(v, higher):
    out = select(v, higher)
    np.testing.assert_array_equal(out["default"], out["held_out"])
    np.testing.assert_array_equal(out["default"], out["oracle"])


def test_ties_go_to_the_grid_order_the_defaults_first():
    v = np.array([[0.5, 0.5, 0.5], [0.2, 0.9, 0.9], [0.4, 0.4, 0.1]])
    out = select(v, True)
    assert list(out["oracle_setting"]) == [0, 1, 0]
    # Left out 0: means of 1,2 are 0.3, 0.65, 0.5 -> setting 1; left out 2: 0.35, 0.7, 0.7 -> 1.
    assert list(out["held_out_setting"]) == [1, 0, 1]
    assert list(select(v, False)["oracle_setting"]) == [0, 0, 2]


def _frame(values, metric="similarity", ids=("default", "a", "b")):
    rows = []
    for e, row in enumerate(values):
        for j, x in enumerate(row):
            rows.append({"dataset": "d", "episode": f"e{e}", "segmenter": "s", "setting_id": ids[j],
                         "setting_order": j, metric: x})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("metric, higher", [("similarity", True), ("hausdorff", False)])
def test_three_way_follows_the_registrys_direction_and_names_the_settings(metric, higher):
    v = [[0.1, 0.9, 0.5], [0.2, 0.8, 0.4], [0.3, 0.1, 0.6]]
    t = three_way(_frame(v, metric), [metric])
    assert list(t["default"]) == [0.1, 0.2, 0.3]
    if higher:
        assert list(t["oracle_setting"]) == ["a", "a", "b"]
        assert list(t["held_out_setting"]) == ["b", "b", "a"]  # left out e0: a 0.45, b 0.5
    else:
        assert list(t["oracle_setting"]) == ["default", "default", "a"]
        assert list(t["held_out_setting"]) == ["default", "default", "default"]


@pytest.mark.parametrize("metric, words", [("count_difference", "no direction"), ("nope", "not a metric")])
def test_a_metric_without_a_direction_is_refused(metric, words):
    frame = _frame([[1, 2, 3]], "similarity").assign(**{metric: 1})
    with pytest.raises(ValueError, match=words):
        three_way(frame, [metric])


def test_a_setting_twice_on_an_episode_is_refused():
    frame = _frame([[0.1, 0.2, 0.3]])
    with pytest.raises(ValueError, match="appears twice on d/e0"):
        three_way(pd.concat([frame, frame]), ["similarity"])


def test_the_critical_difference_is_demsars():
    """Demšar (2006), Table 5(a): q_0.05 = 2.343 (k=3), 2.569 (4), 2.728 (5), 3.164 (10)."""
    for k, q in ((3, 2.343), (4, 2.569), (5, 2.728), (10, 3.164)):
        assert nemenyi_critical_difference(k, 6) == pytest.approx(q * math.sqrt(k * (k + 1) / 36), abs=2e-3)


def test_mean_ranks_share_ties_rank_failures_last_and_test_them():
    values = pd.DataFrame({"a": [0.9, 0.8, 0.7, 0.9], "b": [0.5, 0.8, np.nan, 0.1], "c": [0.1, 0.2, 0.3, 0.2]})
    r = mean_ranks(values, True)
    assert r["ranks"].to_dict() == pytest.approx({"a": 1.125, "b": 2.375, "c": 2.5})
    assert 0 < r["friedman_p_value"] < 1 and r["episodes"] == 4
    assert math.isnan(mean_ranks(values[["a", "b"]], True)["friedman_p_value"])  # k < 3: not defined


# -- the settings of a space ------------------------------------------------------------------
@pytest.mark.parametrize("spec, values", [
    ({"logspace": [-3, 3, 7]}, [0.001, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]),
    ({"linspace": [0, 1, 3]}, [0.0, 0.5, 1.0]),
    ({"range": [2, 11, 4]}, [2, 6, 10]),
    (["l2", "rbf"], ["l2", "rbf"]),
])
def test_a_grid_entry_expands_to_its_values(spec, values):
    assert expand_values("k", spec) == values


@pytest.mark.parametrize("spec, words", [([], "empty list"), ({"range": [1, 1, 1]}, "gives no value"),
                                         ({"logspace": [0, 1, 2.5]}, "num=2.5"), ("l2", "one range spec")])
def test_a_bad_grid_entry_says_what_to_write(spec, words):
    with pytest.raises(ValueError, match=words):
        expand_values("k", spec)


def test_settings_are_the_defaults_then_the_grid_once_each():
    grid = {"model": ["l2", "rbf"], "pen": [None, 1.0]}
    got = grid_settings(grid, {"model": "l2", "pen": None})
    assert got == [{}, {"pen": 1.0}, {"model": "rbf"}, {"model": "rbf", "pen": 1.0}]
    assert [setting_id(s) for s in got] == ["default", "pen=1.0", "model=rbf", "model=rbf,pen=1.0"]
    assert grid_settings({}, {}) == [{}]


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 40), st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_a_random_subset_keeps_the_defaults_and_the_grid_order_and_its_seed(n, bound, seed):
    space = [{}] + [{"i": i} for i in range(1, n)]
    got = select_settings(space, bound, seed)
    assert got[0] == {} and len(got) == min(n, bound)
    assert [s.get("i", 0) for s in got] == sorted(s.get("i", 0) for s in got)
    assert got == select_settings(space, bound, seed)
    assert len({setting_id(s) for s in got}) == len(got)


def test_every_point_of_a_product_is_one_setting():
    grid = {"a": [1, 2, 3], "b": ["x", "y"]}
    got = grid_settings(grid, {"a": 0, "b": "z"})
    assert len(got) == 1 + len(list(itertools.product(*grid.values())))


# -- experiment=tuning through the CLI --------------------------------------------------------
@pytest.mark.slow
def test_the_tuning_sweep_writes_the_three_way_tables_ranks_and_records_every_setting(tmp_path, data_mirror):
    """Two short mocap6 episodes (leave one out needs two), the oracle floor (one setting) and the
    velocity segmenter at its defaults and 2 settings drawn from its grid."""
    from harness_utils import make_toy_project, run_tumbench, sweep_folder
    from pipeline.records import job_records_paths, read_records

    make_toy_project(tmp_path)
    out = run_tumbench(tmp_path, ["-m", "experiment=tuning", "dataset=mocap6", "segmenter=uniform,velocity",
                                  'dataset.episodes=["13_29","13_30"]', "experiment.tuning.max_settings=3",
                                  "matching.chance.draws=20"], mirror=data_mirror)
    root = sweep_folder(out)
    records = [r for p in job_records_paths(root / "runs") for r in read_records(p)]
    velocity = [r for r in records if r["segmenter"] == "velocity"]
    assert len(velocity) == 2 * 3 and len([r for r in records if r["segmenter"] == "uniform"]) == 2
    for r in velocity:  # each record carries its setting, and its parameters are the setting's
        assert all(r["segmenter_params"][k] == v for k, v in r["setting"].items())
        assert "search" not in r["segmenter_params"]
    assert {r["setting_order"] for r in velocity} >= {0} and len({r["setting_id"] for r in velocity}) == 3
    episodes = pd.read_csv(root / "tuning_episodes.csv")
    assert set(episodes["metric"]) == {"similarity", "boundary_f1", "covering", "f1_tcpdbench"}
    assert (episodes["held_out"] <= episodes["oracle"] + 1e-12).all()
    assert (episodes["default"] <= episodes["oracle"] + 1e-12).all()
    uniform = episodes[episodes["segmenter"] == "uniform"]
    assert (uniform["default"] == uniform["oracle"]).all() and (uniform["default"] == uniform["held_out"]).all()
    assert episodes.loc[episodes["metric"] == "similarity", "oracle_chance"].notna().all()
    summary = pd.read_csv(root / "tuning.csv")
    assert set(summary["segmenter"]) == {"uniform", "velocity"} and "gain" in summary
    assert set(pd.read_csv(root / "ranks.csv")["selection"]) == {"default", "held_out", "oracle"}
    index = (root / "index.md").read_text()
    assert "oracle (upper bound, chosen with the labels)" in index and (root / "cd_mocap6.png").stat().st_size > 0


# -- the Fig. 13 report's upper bound (pipeline.stages.upper_bound) ---------------------------
def _tuning_results(path, values):
    """A tuning sweep's sweep_results.csv: the paper's method on 0-0 and 0-2, one row per setting."""
    from evaluation.controls import similarity_metric
    from evaluation.matching import READINGS

    rows = []
    for ep, sims in values.items():
        for order, sim in enumerate(sims):
            row = {"dataset": "tum_kitchen", "episode": ep, "segmenter": "pca_bic_gmm", "status": "success",
                   "setting_id": "default" if order == 0 else f"init=kmeans,tol={order}", "setting_order": order,
                   "n_dims": 5 + order, "n_components": 20 + order, "similarity": sim,
                   "random_similarity_mean": 0.3, "similarity_p_value": 0.01}
            row.update({similarity_metric(r): sim / 2 for r in READINGS})
            rows.append(row)
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_the_upper_bound_names_the_best_setting_and_says_where_the_paper_lies(tmp_path):
    from evaluation.tables import load_paper_fig13
    from pipeline.stages.upper_bound import read_tuning_results, upper_bound_section

    path = _tuning_results(tmp_path / "sweep_results.csv", {"0-0": [0.5, 0.91, 0.7], "0-2": [0.6, 0.4, 0.6]})
    text = "\n".join(upper_bound_section(read_tuning_results(path), path, load_paper_fig13(), ["0-0", "0-2"]))
    assert "upper bound, chosen with the labels" in text
    assert "| 0-0 | configured | 91.00% | `init=kmeans,tol=1` | 6 | 21 | 30.00% | 0.01 | 90.54% |" in text
    assert "the paper's 90.54% is **inside** the method's reach" in text
    assert "**0-2**" in text and "reaches at most 60.00%" in text and "setting `default`" in text  # a tie: the defaults
    assert "is **outside** the method's reach even when tuned on the labels" in text


def test_the_upper_bound_without_a_sweep_says_how_to_make_one_and_refuses_a_foreign_table(tmp_path):
    from evaluation.tables import load_paper_fig13
    from pipeline.errors import DataFormatError
    from pipeline.stages.upper_bound import read_tuning_results, upper_bound_section

    missing = tmp_path / "none.csv"
    assert "run `tumbench experiment=tuning`" in "\n".join(
        upper_bound_section(read_tuning_results(missing), missing, load_paper_fig13(), ["0-0"]))
    foreign = tmp_path / "study.csv"
    foreign.write_text("setting,episode\ndefault,0-0\n")
    with pytest.raises(DataFormatError, match="study.csv.*lacks the columns dataset"):
        read_tuning_results(foreign)


def test_each_setting_is_its_own_mlflow_run_with_its_values():
    from pipeline.stages import tracking

    rec = {"episode": "13_29", "segmenter": "velocity", "status": "success", "setting_id": "method=zvc,threshold=0.3",
           "setting_order": 5, "setting": {"method": "zvc", "threshold": 0.3}}
    assert tracking.setting_params(rec) == {"setting_id": "method=zvc,threshold=0.3", "segmenter.method": "zvc",
                                            "segmenter.threshold": 0.3}
    assert tracking.child_name(rec, ["segmenter=velocity"]) == "13_29 · velocity · method=zvc,threshold=0.3"
    assert tracking.setting_params({"episode": "0-0"}) == {}
