"""Default, held-out and oracle scores of a segmenter over its search space, and their ranks.

TCPDBench (van den Burg & Williams, "An evaluation of change point detection algorithms", 2020)
reports every method twice: at its *default* setting, and at its *oracle* setting, the best of a
grid for each series and each metric, chosen with the ground truth in hand: an upper bound,
never a result. Between the two lies the honest tuned score, *held out*: the setting chosen on
the other episodes of the same dataset and scored on this one (leave one episode out).

Input: a table with one row per (dataset, episode, segmenter, setting) holding ``setting_id``,
``setting_order`` (the setting's place in its grid, the defaults 0: :mod:`pipeline.search_space`)
and one column per metric. Per episode and metric (:func:`three_way`):

``default``
    the value of the setting ``setting_order == 0``.
``held_out``
    the value on this episode of the setting with the best mean over the *other* episodes of
    the dataset (undefined, NaN, on a dataset of one episode).
``oracle``
    the best value of any setting on this episode (upper bound, chosen with the labels).

"Best" follows the metric's direction (:data:`evaluation.metrics.registry.METRICS`,
``higher_is_better``); a metric without one (a count, a runtime) is refused. A missing value (the
fit failed or timed out) counts as the worst possible value where a setting is chosen, so a
setting that failed on a training episode is chosen only if every setting did; the value
reported for a chosen setting that failed is NaN. Ties are broken by the grid's order: the
setting written first wins, the defaults before any other.

Ranks over episodes (:func:`mean_ranks`) follow Demšar, "Statistical comparisons of classifiers
over multiple data sets", JMLR 7:1-30, 2006: rank 1 is the best segmenter on an episode, ties
share the mean rank, the Friedman test (``scipy.stats.friedmanchisquare``) asks whether the mean
ranks differ at all, and two segmenters whose mean ranks differ by less than the Nemenyi critical
difference (:func:`nemenyi_critical_difference`) are not told apart.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from evaluation.metrics.registry import METRICS

#: The three selections, in the order tables show them.
SELECTIONS = ("default", "held_out", "oracle")
#: What every table and figure says of the oracle.
ORACLE_NOTE = "upper bound, chosen with the labels"
#: The identity columns of an input table.
KEYS = ("dataset", "episode", "segmenter", "setting_id", "setting_order")


def higher_is_better(metric: str) -> bool:
    """The direction of ``metric`` in the registry; ValueError for one without a direction."""
    m = METRICS.get(metric)
    if m is None:
        raise ValueError(f"{metric!r} is not a metric of the registry (evaluation.metrics.registry.METRICS)")
    if m.higher_is_better is None:
        raise ValueError(f"{metric!r} has no direction (higher_is_better is None): no setting is better on it")
    return bool(m.higher_is_better)


def _signed(values: np.ndarray, higher: bool) -> np.ndarray:
    """Values turned so that higher is better, a missing value the worst (-inf)."""
    v = np.asarray(values, dtype=float)
    v = v if higher else -v
    return np.where(np.isnan(v), -np.inf, v)


def _first_best(scores: np.ndarray) -> np.ndarray:
    """Per row of ``scores`` (higher is better), the column of its best value; the first of equal
    ones (numpy's argmax returns the first maximum)."""
    return np.argmax(scores, axis=-1)


def select(values: np.ndarray, higher: bool) -> dict[str, np.ndarray]:
    """The three selections on one (dataset, segmenter, metric).

    Parameters
    ----------
    values : ndarray of shape (n_episodes, n_settings)
        The metric per episode (rows) and setting (columns, in grid order: column 0 the
        defaults); NaN where the fit failed.
    higher : bool
        Whether higher values are better.

    Returns
    -------
    dict
        ``default``, ``held_out``, ``oracle``: arrays of ``n_episodes`` values; and
        ``held_out_setting``, ``oracle_setting``: the chosen column per episode (-1 where
        nothing was chosen: held out on one episode, an oracle where every setting failed).
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.shape[1] < 1:
        raise ValueError(f"values must be episodes x settings with at least one setting, got shape {v.shape}")
    n = v.shape[0]
    s = _signed(v, higher)
    rows = np.arange(n)
    oracle_col = _first_best(s)
    oracle_col = np.where(np.isneginf(s[rows, oracle_col]), -1, oracle_col)
    held_col = np.full(n, -1)
    if n > 1:  # a setting that failed on a training episode has the mean -inf
        for e in range(n):
            held_col[e] = _first_best(np.delete(s, e, axis=0).mean(axis=0))
    pick = lambda cols: np.where(cols >= 0, v[rows, np.maximum(cols, 0)], np.nan)  # noqa: E731
    return {"default": v[:, 0].copy(), "held_out": pick(held_col), "oracle": pick(oracle_col),
            "held_out_setting": held_col, "oracle_setting": oracle_col}


def three_way(frame: pd.DataFrame, metrics) -> pd.DataFrame:
    """Default, held-out and oracle per (dataset, segmenter, episode, metric) of ``frame`` (see
    the module docstring; one row per (dataset, episode, segmenter, setting), columns
    :data:`KEYS` and ``metrics``).

    Returns
    -------
    DataFrame
        One row per (dataset, segmenter, episode, metric): ``default``, ``held_out``,
        ``oracle`` and the ids of the settings chosen (``held_out_setting``,
        ``oracle_setting``; empty where none was), and ``settings``, the number tried.
    """
    missing = [c for c in (*KEYS, *metrics) if c not in frame]
    if missing:
        raise ValueError(f"the table lacks the columns {', '.join(missing)}")
    dupes = frame.duplicated(["dataset", "episode", "segmenter", "setting_id"])
    if dupes.any():
        first = frame[dupes].iloc[0]
        raise ValueError(f"setting {first['setting_id']!r} of {first['segmenter']} appears twice on "
                         f"{first['dataset']}/{first['episode']}")
    out = []
    for (dataset, segmenter), group in frame.groupby(["dataset", "segmenter"], sort=False):
        order = group.drop_duplicates("setting_id").sort_values("setting_order", kind="stable")
        if order["setting_order"].iloc[0] != 0:
            raise ValueError(f"{segmenter} on {dataset}: no row of the defaults (setting_order 0)")
        ids = list(order["setting_id"])
        episodes = list(dict.fromkeys(group["episode"]))
        for metric in metrics:
            table = group.pivot(index="episode", columns="setting_id", values=metric).reindex(index=episodes,
                                                                                                columns=ids)
            chosen = select(table.to_numpy(dtype=float), higher_is_better(metric))
            name = lambda cols: ["" if c < 0 else ids[c] for c in cols]  # noqa: E731
            out.append(pd.DataFrame({
                "dataset": dataset, "segmenter": segmenter, "episode": episodes, "metric": metric,
                **{k: chosen[k] for k in SELECTIONS},
                "held_out_setting": name(chosen["held_out_setting"]),
                "oracle_setting": name(chosen["oracle_setting"]), "settings": len(ids)}))
    columns = ["dataset", "segmenter", "episode", "metric", *SELECTIONS, "held_out_setting", "oracle_setting",
               "settings"]
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=columns)


def held_out_gain(table: pd.DataFrame) -> pd.DataFrame:
    """Per (dataset, segmenter, metric): the mean over episodes of held-out minus default, turned
    so that a positive gain is an improvement (default minus held-out for a lower-is-better
    metric): how much a method gains from settings chosen on other episodes."""
    t = table.copy()
    sign = t["metric"].map(lambda m: 1.0 if higher_is_better(m) else -1.0)
    t["gain"] = sign * (t["held_out"] - t["default"])
    return (t.groupby(["dataset", "segmenter", "metric"], sort=False)
            .agg(default=("default", "mean"), held_out=("held_out", "mean"), oracle=("oracle", "mean"),
                 gain=("gain", "mean"), episodes=("episode", "count")).reset_index())


def rank_matrix(values: pd.DataFrame, higher: bool) -> pd.DataFrame:
    """Ranks of the segmenters (columns) on every episode (rows) of ``values``: 1 the best,
    ties sharing their mean rank, a missing value ranked last (Demšar 2006)."""
    signed = pd.DataFrame(_signed(values.to_numpy(dtype=float), higher), index=values.index, columns=values.columns)
    return signed.rank(axis=1, ascending=False, method="average")


def nemenyi_critical_difference(k: int, n: int, alpha: float = 0.05) -> float:
    """The Nemenyi test's critical difference of mean ranks for ``k`` methods over ``n`` data
    sets: ``q_alpha * sqrt(k (k + 1) / (6 n))`` (Demšar 2006, section 3.2.2), where ``q_alpha`` is
    the studentized range's upper ``alpha`` quantile for ``k`` groups and infinite degrees of
    freedom, divided by sqrt(2) (``scipy.stats.studentized_range``; Demšar's table gives 2.343
    for k = 3, 2.569 for k = 4 at alpha = 0.05)."""
    from scipy.stats import studentized_range

    if k < 2 or n < 1:
        raise ValueError(f"a critical difference needs k >= 2 methods and n >= 1 data sets, got k={k}, n={n}")
    q = studentized_range.ppf(1 - alpha, k, np.inf) / math.sqrt(2)
    return float(q * math.sqrt(k * (k + 1) / (6 * n)))


def mean_ranks(values: pd.DataFrame, higher: bool, alpha: float = 0.05) -> dict:
    """Mean ranks of the segmenters (columns) over the episodes (rows) of ``values``, the
    Friedman test and the Nemenyi critical difference.

    Returns
    -------
    dict
        ``ranks`` (Series, best first), ``episodes``, ``friedman_statistic`` and
        ``friedman_p_value`` (NaN with fewer than 3 segmenters or 2 episodes: the test is not
        defined), ``critical_difference`` (NaN with fewer than 2 segmenters) and ``alpha``.
    """
    ranks = rank_matrix(values, higher)
    k, n = ranks.shape[1], ranks.shape[0]
    stat = p = math.nan
    if k >= 3 and n >= 2:
        from scipy.stats import friedmanchisquare

        res = friedmanchisquare(*ranks.to_numpy().T)  # it ranks within episodes: the ranks give the same test
        stat, p = float(res.statistic), float(res.pvalue)
    cd = nemenyi_critical_difference(k, n, alpha) if k >= 2 and n >= 1 else math.nan
    return {"ranks": ranks.mean(axis=0).sort_values(kind="stable"), "episodes": n, "friedman_statistic": stat,
            "friedman_p_value": p, "critical_difference": cd, "alpha": alpha}
