"""experiment=tssb: the published sheets, the side-by-side table and the generated paragraph from a
small fixture of results (fast), and one cheap end-to-end sweep (slow)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import compose_config
from harness_utils import make_toy_project, run_tumbench, sweep_folder
from pipeline.errors import ConfigError, DataFormatError
from pipeline.stages.tssb_report import (PUBLISHED_DIR, PUBLISHED_SHEETS, load_published, methods_from_config,
                                         our_covering, side_by_side, tssb_section)

#: The README table of the benchmark's repository: mean covering (%), mean rank, wins & ties.
README = {"ClaSP": (85.47, 1.5, 54), "BinSeg": (57.49, 2.8, 12), "PELT": (58.1, 2.9, 12), "FLOSS": (56.74, 3.1, 12),
          "Window": (40.1, 4.3, 7), "BOCD": (44.88, 4.3, 6), "ESPRESSO": (44.36, 4.6, 4)}


def test_the_published_sheet_reproduces_the_benchmarks_readme_table():
    pub = load_published("unknown")
    table = side_by_side(pub, pd.DataFrame(index=pub.index), []).set_index("method")
    for method, (covering, rank, wins) in README.items():
        row = table.loc[method]
        assert (round(100 * row.published_covering, 2), round(row.published_mean_rank, 1), row.published_wins) \
            == (covering, rank, wins), method
    assert list(table.index[:1]) == ["ClaSP"] and table["series"].eq(75).all()
    assert load_published("known")["ClaSP"].mean() == pytest.approx(0.9307, abs=5e-5)


@pytest.mark.parametrize("edit, message", [
    (lambda text: text.replace("0.816", "0.817", 1), "is not the published sheet's"),
])
def test_a_changed_published_sheet_is_refused(tmp_path, edit, message):
    for name, _, _ in PUBLISHED_SHEETS.values():
        shutil.copy(PUBLISHED_DIR / name, tmp_path / name)
    path = tmp_path / PUBLISHED_SHEETS["unknown"][0]
    path.write_text(edit(path.read_text()))
    with pytest.raises(DataFormatError, match=message):
        load_published("unknown", tmp_path)


def _config(*overrides):
    return compose_config("experiment=tssb", "cache_dir=.cache", *overrides)


def _records(rows):
    """A results frame as the sweep's records give it: (series, segmenter, covering or status)."""
    out = []
    for series, seg, value in rows:
        ok = not isinstance(value, str)
        out.append({"dataset": "tssb", "episode": series, "segmenter": seg, "status": "success" if ok else value,
                    "covering": value if ok else np.nan, "error": None if ok else "told to fail"})
    return pd.DataFrame(out)


SERIES = ["Adiac", "ArrowHead", "Beef", "BeetleFly"]


def _fixture():
    pub, known = load_published("unknown"), load_published("known")
    rows = [(s, "clasp", pub.at[s, "ClaSP"] - 1e-12) for s in SERIES]  # the published ClaSP, to rounding
    rows += [(s, "clasp_known", known.at[s, "ClaSP"] - 0.01) for s in SERIES]  # 0.01 below: within 0.02
    pelt = {"Adiac": 0.303, "ArrowHead": 0.5, "Beef": 0.9, "BeetleFly": "failed"}  # Beef +0.4 over 0.5
    rows += [(s, "pelt_tssb", v) for s, v in pelt.items()]
    rows += [(s, "pelt", 0.1) for s in SERIES]  # named nowhere in experiment.tssb.methods
    rows += [(s, "zero", 0.25) for s in SERIES]
    return _records(rows), pub


def test_the_report_puts_the_published_table_beside_ours(tmp_path):
    frame, pub = _fixture()
    lines = tssb_section(tmp_path, frame, _config())
    text = "\n".join(lines)
    table = pd.read_csv(tmp_path / "tssb_table_unknown.csv").set_index("method")
    sub = pub.loc[SERIES]
    ranks = sub.rank(axis=1, method="min", ascending=False)
    clasp = table.loc["ClaSP"]
    assert clasp.segmenter == "clasp" and table.loc["PELT"].segmenter == "pelt_tssb"
    assert clasp.series == 4 and clasp.difference == pytest.approx(0)
    assert clasp.published_covering == pytest.approx(sub["ClaSP"].mean()) and clasp.covering == pytest.approx(clasp.published_covering)
    assert clasp.published_mean_rank == pytest.approx(ranks["ClaSP"].mean())
    # PELT: ours in place of the published column; the failed series ranks last and is left out of the mean.
    field = sub.copy()
    field["PELT"] = [0.303, 0.5, 0.9, np.nan]
    pelt = table.loc["PELT"]
    assert pelt.covering == pytest.approx((0.303 + 0.5 + 0.9) / 3) and pelt.failed == 1
    field_rank = field.rank(axis=1, method="min", ascending=False, na_option="bottom")
    assert pelt.mean_rank == pytest.approx(field_rank["PELT"].mean()) and pelt.mean_rank != pelt.published_mean_rank
    assert pelt.wins == int((field_rank["PELT"] == 1).sum())
    # zero: one more column of the field, not published
    zero = table.loc["(zero, not published)"]
    assert zero.covering == pytest.approx(0.25) and np.isnan(zero.published_covering)
    # the first table of the report is this one, in the README's units
    first = next(i for i, line in enumerate(lines) if line.startswith("| method"))
    assert lines[first + 2].startswith("| ClaSP | clasp | ") and "+0.00 points" in lines[first + 2]
    # known sheet: its own table; the generated paragraph names who reproduces and what moves PELT
    known = pd.read_csv(tmp_path / "tssb_table_known.csv").set_index("method")
    assert known.loc["ClaSP"].difference == pytest.approx(-0.01)
    assert "ClaSP (clasp, number of change points learned): mean covering" in text
    assert "a difference of +0.0000, which reproduces it within 0.02" in text
    assert "(clasp_known, number of change points given)" in text and "-0.0100, which reproduces it" in text
    assert pelt.difference == pytest.approx(0.4 / 3)  # paired, over the three that succeeded
    assert "PELT (pelt_tssb, number of change points learned)" in text and "a difference of +0.1333, which does not " \
        "reproduce it within 0.02 (ours failed on 1 series, left out of our mean and of the paired difference). " \
        "The series that move it most: Beef (0.900 against 0.500); together +0.1333 of the +0.1333." in text
    # zero scores 0.25 everywhere; no published method does on these four series
    assert "Published methods that score as zero does (within 0.0015, the sheets' precision), of 4 series: " \
        "ESPRESSO on 0, BOCD on 0" in text
    per_series = pd.read_csv(tmp_path / "tssb_per_series.csv")
    assert len(per_series) == 3 * 4 and (tmp_path / "tssb_scatter.png").stat().st_size > 0  # 3 published methods
    assert "| BeetleFly | pelt_tssb | failed | told to fail |" in text
    assert table.loc["(pelt, not published)"].covering == pytest.approx(0.1)


@pytest.mark.parametrize("override, key", [
    ("experiment.tssb.methods.pelt_tssb.sheet=nope", "experiment.tssb.methods.pelt_tssb.sheet"),
    ("experiment.tssb.methods.pelt_tssb.published=Pelt", "experiment.tssb.methods.pelt_tssb.published"),
    ("experiment.tssb.methods.binseg_tssb.published=PELT", "experiment.tssb.methods.pelt_tssb.published"),
    ("experiment.tssb.methods.zero.sheet=known", "experiment.tssb.methods.zero"),
])
def test_bad_methods_are_refused_naming_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        methods_from_config(_config(override))
    assert err.value.key == key, str(err.value)


def test_our_covering_is_missing_where_a_run_failed():
    frame = _records([("A", "pelt", 0.5), ("B", "pelt", "timeout"), ("A", "zero", 0.2)])
    table = our_covering(frame)
    assert table.loc["A", "pelt"] == 0.5 and np.isnan(table.loc["B", "pelt"]) and np.isnan(table.loc["B", "zero"])


# --- end to end ------------------------------------------------------------------------------------------


ZERO_STANDIN = """# Stand-in for TCPDBench's zero baseline until its own segmenter exists: one segment.
_target_: pipeline.segmenters.uniform.UniformSegmenter
n_segments: 1
"""


@pytest.mark.slow
def test_experiment_tssb_end_to_end_on_three_short_series(tmp_path, data_mirror, tssb_dir):
    project = tmp_path / "project"
    conf = make_toy_project(project)
    if not (Path(__file__).parents[1] / "conf" / "segmenter" / "zero.yaml").exists():
        (conf / "segmenter" / "zero.yaml").write_text(ZERO_STANDIN)
    # The harness's pelt stands beside the published PELT here (the experiment's own is pelt_tssb).
    out = run_tumbench(project, ["experiment=tssb", "dataset.episodes=[Chinatown,TwoLeadECG,ECGFiveDays]",
                                 "segmenter=pelt,zero", "experiment.tssb.methods.pelt_tssb.sheet=null",
                                 "experiment.tssb.methods.pelt_tssb.published=null",
                                 "+experiment.tssb.methods.pelt={sheet:unknown,published:PELT}"], mirror=data_mirror)
    root = sweep_folder(out)
    text = (root / "index.md").read_text()
    assert "## TSSB: the published table beside ours" in text and (root / "tssb_scatter.png").exists()
    table = pd.read_csv(root / "tssb_table_unknown.csv").set_index("method")
    assert not (root / "tssb_table_known.csv").exists()  # no method of the known sheet ran
    assert table.loc["PELT"].segmenter == "pelt" and table.loc["PELT"].series == 3 and table.loc["PELT"].failed == 0
    assert "PELT (pelt, number of change points learned): mean covering" in text
    records = [json.loads(line) for p in sorted((root / "runs").glob("*/records.jsonl"))
               for line in p.read_text().splitlines()]
    zero = {r["episode"]: r for r in records if r["segmenter"] == "zero"}
    # The zero baseline exactly as its definition gives it: covering = sum of squared segment
    # lengths / n^2, F1 (TCPDBench) = 2 R / (1 + R) with R = 1 / (change points + 1).
    for name, rec in zero.items():
        cps = rec["provenance"]["change_points"]
        lengths = np.diff([0, *cps, rec["frames"]])
        assert rec["covering"] == pytest.approx((lengths ** 2).sum() / rec["frames"] ** 2)
        r = 1 / (len(cps) + 1)
        assert rec["f1_tcpdbench"] == pytest.approx(2 * r / (1 + r))
    assert "Published methods that score as zero does" in text and "Window on 3" in text  # Window is zero on all 75
    assert table.loc["(zero, not published)"].covering == pytest.approx(np.mean([z["covering"] for z in zero.values()]))
