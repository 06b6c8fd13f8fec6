"""The reproduction study's aggregate: its pure functions on hand-made records, and one reduced
study through the CLI (two D', four settings) that shares its fits with itself and with fig13."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from evaluation.matching import READINGS
from evaluation.tables import load_paper_fig13
from pipeline.stages import study


def record(variant, *, k=10, dims=3, sim=0.5, chance=0.3, cap=0, boundaries=None, frames=100, status="success",
           episode="0-0"):
    rec = {"variant": variant, "episode": episode, "status": status, "segmenter": "pca_bic_gmm", "n_dims": dims, "n_components": k,
           "n_segments": k, "n_dims_at_k_cap": cap, "n_dims_tried": 5, "selected_at_k_cap": False,
           "frames": frames, "boundaries": boundaries if boundaries is not None else list(range(10, 100, 10)),
           "runtime_s": 1.0, "cached": False, "n_reference": 20}
    for i, r in enumerate(READINGS):
        m = f"similarity_{r}"
        rec.update({m: sim + 0.1 * i, f"random_{m}_mean": chance, f"uniform_{m}": chance,
                    f"{m}_lift": sim + 0.1 * i - chance, f"{m}_p_value": 0.01})
    return rec


def test_split_setting():
    assert study.split_setting("reg_covar:1e-6") == ("reg_covar", "1e-6")
    assert study.split_setting("default") == ("default", "")


def test_segment_length_cv():
    assert study.segment_length_cv([25, 50, 75], 100) == 0.0  # equal lengths
    assert study.segment_length_cv([10], 40) == pytest.approx(10 / 20)  # lengths 10, 30: std 10, mean 20
    assert study.segment_length_cv([], 50) == 0.0


def test_study_rows_skip_labels_only_and_put_the_default_first():
    recs = [record("reg_covar:1e-6", k=40), record(None, k=10), {"variant": "x", "status": "labels_only", "episode": "0-2"}]
    rows = study.study_rows(recs)
    assert rows["setting"].tolist() == ["default", "reg_covar:1e-6"]
    assert rows["factor"].tolist() == ["default", "reg_covar"]
    assert rows.loc[0, "segment_cv"] == 0.0
    assert rows.loc[1, f"lift_{READINGS[0]}"] == pytest.approx(0.2)


def test_factor_summary_states_the_measured_ranges():
    rows = study.study_rows([record("default", k=10, sim=0.5), record("init:kmeans", k=30, sim=0.4, cap=3)])
    text = study.factor_summary(rows, "init")
    assert text.startswith("**init.**")
    assert "K over 10 to 30" in text and "cap-bound D' count over 0 to 3" in text
    assert "50.0%" in text and "40.0%" in text
    assert "lift stays at or below +20.0 points (largest at `default`)" in text


def test_factor_effects_against_the_default():
    rows = study.study_rows([record("default", k=10, sim=0.5), record("tol:1e-4", k=12, sim=0.45),
                             record("tol:1e-2", k=9, sim=0.6), record("init:kmeans", k=10, sim=0.5)])
    eff = study.factor_effects(rows).set_index("factor")
    assert eff.loc["tol", "max_abs_similarity_change"] == pytest.approx(0.1)
    assert eff.loc["tol", "largest_mover"] == "tol:1e-2"
    assert eff.loc["tol", "K_min"] == 9 and eff.loc["tol", "K_max"] == 12
    assert eff.loc["init", "max_abs_similarity_change"] == 0.0
    assert eff.index.tolist() == ["tol", "init"]  # sorted by the similarity change


def test_paper_position_says_when_no_setting_comes_near():
    paper = load_paper_fig13()
    rows = study.study_rows([record("default", k=30, dims=3, sim=0.4), record("k_max:50", k=80, dims=9, sim=0.45)])
    lines = study.paper_position(rows, paper)
    assert "the paper's D' 8 is inside measured (3 to 9" in lines[0]
    assert "the paper's basis skills 72 is inside measured (30 to 80; closest: `k_max:50` with 80)" in lines[0]
    assert "above every setting" in lines[0]
    assert lines[1].startswith("No setting measured comes near the paper's similarity on 0-0")


def test_explain_differences_with_and_without_a_study(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)     # the project: a report names a path inside it relative to it
    paper = load_paper_fig13()
    recs = [record("default", k=30, cap=2)]
    absent = study.explain_differences(recs, None, tmp_path / "reproduction_study" / "study.csv", paper)
    text = "\n".join(absent)
    assert "Ours (pca_bic_gmm): D'=3, K=30, 30 basis skills" in text and "the paper's: D'=8, 72 basis skills, 90.54%" in text
    assert "decided K at 2 of the 5 D'" in text
    assert "| both_ends (headline) | 50.00 | 30.00 | 30.00 | 20.00 | 0.01 |" in text
    assert "No reproduction study results were found at `reproduction_study/study.csv`" in text
    assert str(tmp_path) not in text
    toy = {k: v for k, v in recs[0].items() if k not in ("n_dims", "n_components", "n_dims_at_k_cap")}
    text = "\n".join(study.explain_differences([dict(toy, segmenter="toy")], None, tmp_path / "s.csv", paper))
    assert "Ours (toy): 30 basis skills" in text and "cap" not in text
    rows = study.study_rows([record("default", k=30), record("init:kmeans", k=50, sim=0.3)])
    text = "\n".join(study.explain_differences(recs, rows, tmp_path / "reproduction_study" / "study.csv", paper,
                                               copy=tmp_path / "run" / "reproduction_study.csv"))
    assert "| 0-0 | init | 1 | 50-50 | 20 | 20.0 |" in text
    assert ("(latest study: `reproduction_study/study.csv`, copied beside this report as "
            "[reproduction_study.csv](reproduction_study.csv); 2 settings)") in text
    assert "No reproduction study results" not in text and "did not give this run's" not in text


# -- one reduced study through the CLI ----------------------------------------------------------------
@pytest.mark.slow(cost_s=16)
def test_reduced_study_end_to_end_shares_fits_and_feeds_fig13(tmp_path, data_mirror):
    from harness_utils import make_toy_project, run_folder, run_tumbench, sweep_folder

    make_toy_project(tmp_path)
    # One fitting process: the wiring is checked here; parallel fits give the same selection
    # (tests/test_pca_bic_gmm.py) and are run end to end by the determinism test of test_harness.
    reduced = ["segmenter.n_dims=[2,3]", "segmenter.k_max=12", "dataset.episodes=[0-0]", "matching.chance.draws=200",
               "segmenter.n_jobs=1"]
    settings = "default,selection:lowest_bic,reg_covar:1e-6,min_reference_length:2"
    out = run_tumbench(tmp_path, ["experiment=reproduction_study", f"experiment.variant={settings}",
                                  *reduced], mirror=data_mirror, timeout=900, mlflow=True)
    rep = sweep_folder(out)
    rows = pd.read_csv(rep / "study.csv").set_index("setting")
    assert set(rows.index) == set(settings.split(","))
    for col in ("n_dims", "n_components", "n_dims_at_k_cap", "segment_cv", "runtime_s",
                *[f"{p}_{r}" for r in READINGS for p in ("similarity", "chance", "lift", "p")]):
        assert rows[col].notna().all(), col
    assert rows.loc["min_reference_length:2", "cached"]  # same fit as the default: the stage cache's
    # Each (data, D', settings) sweep was fitted once: 2 D' x {default, reg_covar 1e-6}; the
    # selection rule re-used the default's.
    assert len(list((tmp_path / ".cache" / "pca_bic_gmm_sweep" / "per_dims").glob("*.npz"))) == 4
    index = (rep / "index.md").read_text()
    assert "## Per factor (generated from the table)" in index and "**reg_covar.**" in index
    assert "## Where the paper's numbers fall" in index and (rep / "lift.png").stat().st_size > 10_000
    # MLflow: the sweep's parent run and one child per setting (and episode).
    import mlflow

    client = mlflow.tracking.MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = client.get_experiment_by_name("tumbench/reproduction_study")
    runs = client.search_runs([exp.experiment_id])
    parents = [r for r in runs if r.data.tags.get("tumbench.kind") == "sweep"]
    children = [r for r in runs if r.data.tags.get("tumbench.kind") == "child"]
    assert len(parents) == 1 and len(children) == 4
    assert {c.data.tags["mlflow.parentRunId"] for c in children} == {parents[0].info.run_id}
    # fig13 with the same settings re-uses the study's default fit, and explains itself from it.
    out = run_tumbench(tmp_path, [*reduced, f"report.study_results={rep / 'study.csv'}"],
                       mirror=data_mirror)
    fig13 = run_folder(out)
    rec = json.loads((fig13 / "records.jsonl").read_text().splitlines()[0])
    assert rec["cached"] and rec["n_components"] == rows.loc["default", "n_components"]
    text = (fig13 / "index.md").read_text()
    assert "## Why the numbers differ from the paper's (generated from the measurements)" in text
    assert "| 0-0 | reg_covar | 1 |" in text and "No reproduction study results" not in text
    # The table it was generated from is beside it and linked by its name, so the link resolves in
    # the run folder and in reports/fig13/ alike.
    assert (fig13 / "reproduction_study.csv").read_bytes() == (rep / "study.csv").read_bytes()
    assert "copied beside this report as [reproduction_study.csv](reproduction_study.csv)" in text
    assert not math.isnan(rows.loc["default", f"chance_{READINGS[0]}"])


def test_ranges_that_print_alike_are_one_value():
    assert study._range([0.2001, 0.2004], lambda v: f"{v:.2f}") == "0.20"
    assert study._range([1, 3], str) == "1 to 3"
    assert study._range([float("nan")], str) == "n/a"
