"""`tumbench --help` is the tool's own: what it is, the experiments and groups, example commands."""

from __future__ import annotations

import subprocess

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
