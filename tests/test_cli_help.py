"""`tumbench --help` is the tool's own: what it is, the experiments and groups, example commands."""

from __future__ import annotations

import subprocess

import pytest

from harness_utils import tumbench_cmd


def test_help_names_the_tool_lists_experiments_and_shows_examples(tmp_path):
    out = subprocess.run(tumbench_cmd() + ["--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert text.startswith("tumbench: ") and "Humanoids 2012" in text
    assert "Powered by Hydra" not in text                       # not Hydra's generic text
    experiments = next(line for line in text.splitlines() if line.startswith("experiment: "))
    for name in ("fig13", "ablation_tolerance", "ablation_pca_range", "compare_segmenters", "reproduction_study"):
        assert name in experiments
    for group in ("dataset: ", "segmenter: ", "matching: ", "tracking: "):
        assert any(line.startswith(group) for line in text.splitlines()), group
    examples = [line for line in text.splitlines() if line.strip().startswith("tumbench")]
    assert len(examples) >= 5
    assert not list(tmp_path.iterdir())                         # --help writes nothing


def test_cfg_job_resolve_prints_no_unresolved_interpolation(tmp_path):
    """The README's command for the resolved config prints values, not ``${...}``."""
    out = subprocess.run(tumbench_cmd() + ["--cfg", "job", "--resolve"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "matching:" in out.stdout and "${" not in out.stdout
    assert not list(tmp_path.iterdir())


def test_final_summary_puts_each_headline_beside_chance_and_the_paper():
    from omegaconf import OmegaConf

    from pipeline.stages.runner import headline_lines

    cfg = OmegaConf.create({"matching": {"tolerance": 4, "rule": "optimal", "reading": "both_ends"}})
    records = [{"dataset": "tum_kitchen", "episode": "0-0", "segmenter": "pca_bic_gmm", "similarity": 0.0575,
                "random_similarity_mean": 0.0651, "similarity_lift": -0.0076, "similarity_p_value": 0.665},
               {"dataset": "tum_kitchen", "episode": "1-0", "segmenter": "pca_bic_gmm", "similarity": 0.1},
               {"dataset": "tum_kitchen", "episode": "0-1", "status": "labels_only"}]
    lines = headline_lines(records, cfg)
    assert "tau=4" in lines[0] and "both_ends" in lines[0]
    assert lines[1].strip() == ("tum_kitchen/0-0 pca_bic_gmm: 5.75% vs chance 6.51% (lift -0.76 points, "
                                "p=0.665); paper: 90.54%")
    assert "paper" not in lines[2] and "chance" not in lines[2]   # 1-0 is not in Fig. 13; no control
    assert len(lines) == 3                                        # labels-only episodes have no line
    many = headline_lines([dict(records[1], episode=str(i)) for i in range(10)], cfg, limit=3)
    assert many[-1].strip() == "... 7 more; mean over 10 episodes 10.00%"
    assert headline_lines(records[2:], cfg) == []


@pytest.mark.parametrize("record,said", [({"runtime_s": 80.71, "cached": True}, "cached (fitted in 80.7 s)"),
                                         ({"runtime_s": 80.71, "cached": False}, "fitted in 80.7 s"),
                                         ({"status": "failed"}, "fitted in 0.0 s")])
def test_a_cached_fit_reads_as_cached_with_the_time_of_its_fit(record, said):
    """The log line and the report say "cached (fitted in 80.7 s)": the time is the original fit's."""
    from pipeline.records import fit_time

    assert fit_time(record) == said


@pytest.mark.parametrize("variant,keys,overrides,setting", [
    ("lower_0.80", "experiment.variant", ["experiment.variant=lower_0.80", "seed=1"], "variant lower_0.80"),
    (None, "dataset,segmenter", ["dataset=mocap6", "segmenter=hmm", "seed=1"], "dataset=mocap6, segmenter=hmm"),
])
def test_a_sweep_jobs_summary_names_its_setting(monkeypatch, variant, keys, overrides, setting):
    from omegaconf import OmegaConf

    from pipeline import hydra_context
    from pipeline.stages import runner

    monkeypatch.setattr(hydra_context, "in_multirun", lambda: True)
    monkeypatch.setattr(runner, "task_overrides", lambda: overrides)
    monkeypatch.setenv(hydra_context.SWEEP_KEYS_ENV, keys)
    cfg = OmegaConf.create({"experiment": {"name": "ablation_pca_range", "variant": variant}})
    assert runner.run_setting(cfg) == setting
    result = runner.RunResult(outcomes=[runner.EpisodeOutcome({"status": "success"})], wall_time_s=2.0)
    assert runner.summary_head(result, cfg, setting) == (f"tumbench ablation_pca_range [{setting}]: 1 episode(s) "
                                                         "(1 success) in 2.0 s")
    monkeypatch.setattr(hydra_context, "in_multirun", lambda: False)   # a plain run names its variant only
    assert runner.run_setting(cfg) == ("variant lower_0.80" if variant else "")
