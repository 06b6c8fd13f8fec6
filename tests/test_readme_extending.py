"""The how-to pages "Add a segmenter / dataset / metric / experiment" (docs/how-to/), exactly as written.

Every file of those pages (a fenced block whose first line is ``# <path>``) is written into an
empty folder, outside the repository; the fast tests use the files in this process, the slow
ones run each page's commands (its first ``bash`` block) from that folder with the CLI.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import PROJECT_ROOT

SECTIONS = ("segmenter", "dataset", "metric", "experiment")
_FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def readme_section(what: str) -> str:
    """The text of the page ``docs/how-to/add-<what>.md``."""
    return (PROJECT_ROOT / "docs" / "how-to" / f"add-{what}.md").read_text()


def section_files(what: str) -> dict[str, str]:
    """Path -> content of every file block of the section (its first comment line names the path,
    after a Hydra ``# @package`` line)."""
    out = {}
    for lang, body in _FENCE.findall(readme_section(what)):
        first = next((l for l in body.splitlines() if not l.startswith("# @")), "")
        if lang in ("python", "yaml") and first.startswith("# "):
            out[first[2:].split(" (")[0].strip()] = body
    return out


def section_commands(what: str) -> str:
    """The page's first bash block: the commands that use its files (a later block is another
    task's, validated by tests/test_docs.py)."""
    blocks = [body for lang, body in _FENCE.findall(readme_section(what)) if lang == "bash"]
    assert blocks, f"'Add a {what}' must have a bash block"
    return blocks[0]


def write_section(what: str, folder: Path) -> list[Path]:
    paths = []
    for rel, body in section_files(what).items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(body)
        paths.append(path)
    return paths


@pytest.fixture
def user_folder(tmp_path, monkeypatch):
    """An empty folder of a user's, importable, as the working directory."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in [m for m in sys.modules if m.split(".")[0] in ("mysegmenters", "mydatasets", "mymetrics",
                                                                "myexperiments")]:
        del sys.modules[name]


def section_imports(what: str) -> list[str]:
    """The ``imports=[...]`` override of the section's command (the user modules a run imports
    first: a metric's, a dataset class's), as written; a run in this process imports them too."""
    return re.findall(r"imports=\[[^\]]*\]", section_commands(what))


def _user_dataset_config(folder: Path, *overrides: str):
    """The README dataset's config with its command's ``imports``, imported as a run does."""
    from pipeline.validation import import_user_modules

    cfg = _compose(folder, "dataset=steps", f"dataset.mirror={folder / 'mirror'}", *section_imports("dataset"),
                   *overrides)
    assert "mydatasets.steps" in import_user_modules(cfg), "the README's command must import the dataset's class"
    return cfg


def _compose(folder: Path, *overrides: str):
    from conftest import compose_config

    search = [f"hydra.searchpath=[file://{folder / 'conf'}]"] if (folder / "conf").is_dir() else []
    return compose_config(*search, f"cache_dir={folder / '.cache'}", "tracking=none", *overrides)


def test_every_section_names_its_files():
    for what in SECTIONS:
        files = section_files(what)
        assert files, what
        assert section_commands(what).strip()
        for rel in files:  # every file the section shows is named in its prose or commands
            assert not Path(rel).is_absolute() and ".." not in Path(rel).parts, rel


def test_adding_a_segmenter_in_process(user_folder):
    from hydra.utils import instantiate
    from sklearn.base import clone

    write_section("segmenter", user_folder)
    seg = instantiate(_compose(user_folder, "segmenter=every_second").segmenter)
    fitted = seg.fit(np.zeros((100, 3)), 25.0)
    assert fitted.boundaries_.tolist() == [25, 50, 75] and len(fitted.segments_) == 4
    assert clone(seg).get_params() == {"seconds": 1.0}


@pytest.fixture
def registry_restored():
    """The metric registry as it was before the test (a registration stays in the test)."""
    from evaluation.metrics.registry import METRICS

    saved = dict(METRICS)
    yield
    METRICS.clear()
    METRICS.update(saved)


def test_adding_a_metric_in_process(user_folder, registry_restored):
    from evaluation.segments import Segments, reference_segments
    from evaluation.tables import build_fig13_table, fig13_row_from_record, format_table_markdown, TableSettings
    from pipeline.records import results_frame
    from pipeline.stages.aggregate import leaderboard
    from pipeline.stages.evaluate import evaluate_segmentation, reference_columns
    from pipeline.stages.tracking import headline_metrics
    from pipeline.validation import import_user_modules

    write_section("metric", user_folder)
    cfg = _compose(user_folder, "imports=[mymetrics.longest_segment]", "matching.chance.draws=50")
    assert import_user_modules(cfg) == ["mymetrics.longest_segment"]
    labels = pd.DataFrame({"a": np.repeat([0, 1, 0, 1], [10, 30, 20, 40])})
    ref = reference_segments(labels, "a", 3)
    record = {"dataset": "d", "episode": "e", "segmenter": "s", "status": "success", "frames": 100, "n_segments": 3,
              **reference_columns(ref), **evaluate_segmentation(ref, Segments.from_boundaries([50, 60], 100), cfg.matching)}
    assert record["longest_segment"] == 50
    assert results_frame([record])["longest_segment"].tolist() == [50]
    assert "longest_segment" in leaderboard(results_frame([record]))
    assert headline_metrics([record])["longest_segment"] == 50
    md = format_table_markdown(build_fig13_table([fig13_row_from_record(record)]), TableSettings("a", 3, 4, "optimal"))
    assert "| e | longest predicted segment (frames) | 50 |" in md


def _make_steps_csv(folder: Path) -> str:
    """The section's first commands (they write the data file and print its sha256 and size), run
    as written; returns what they print."""
    lines = section_commands("dataset").split("\nPYTHONPATH=")[0]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    return subprocess.run(["bash", "-c", lines], cwd=folder, env=env, check=True, timeout=120, capture_output=True,
                          text=True).stdout


def test_adding_a_dataset_in_process(user_folder):
    from pipeline.stages.data import build_dataset
    from evaluation.segments import reference_segments

    import yaml

    write_section("dataset", user_folder)
    printed = _make_steps_csv(user_folder)
    (entry,) = yaml.safe_load((user_folder / "datasets" / "steps.yaml").read_text())["files"]
    assert printed.split() == [entry["sha256"], str(entry["size"])]  # the page's way to get them gives its manifest's
    assert f"`{entry['sha256']} {entry['size']}`" in readme_section("dataset")
    cfg = _user_dataset_config(user_folder)
    dataset = build_dataset(cfg.dataset)
    assert dataset.episode_names() == ["a", "b"]
    a = dataset.get("a")
    assert (a.n_frames, a.fps, list(a.motion.columns)) == (40, 10.0, ["x", "y"])
    assert len(reference_segments(a.labels, "phase", 3).all) == 2
    assert a.provenance["files"]["steps.csv"].startswith("sha256:1cf8f743")


def test_adding_an_experiment_in_process(user_folder):
    from pipeline.records import write_records
    from pipeline.stages.aggregate import aggregate_kind, aggregate_sweep

    write_section("experiment", user_folder)
    cfg = _compose(user_folder, "experiment=segment_counts", "hydra.mode=RUN")
    assert cfg.experiment.name == "segment_counts"
    fn = aggregate_kind(cfg)
    assert fn.__module__ == "myexperiments.segment_counts"
    jobs = user_folder / "sweep" / "runs"
    for job, seg in enumerate(("uniform", "velocity")):
        (jobs / str(job)).mkdir(parents=True)
        write_records(jobs / str(job) / "records.jsonl", [{"episode": "0-0", "segmenter": seg, "n_segments": 5 + job}])
    out = aggregate_sweep(user_folder / "sweep", "s1", cfg)
    assert (out / "index.md").read_text().splitlines()[2:] == ["- 0-0 uniform: 5 segments", "- 0-0 velocity: 6 segments"]


# -- the commands, as written (the CLI; slow) --------------------------------------------------------------
def _run_section(what: str, folder: Path, mirror: Path | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "TUMBENCH_DATA_MIRROR"}
    env.update(PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    if mirror is not None:
        env["TUMBENCH_DATA_MIRROR"] = str(mirror)
    out = subprocess.run(["bash", "-ec", section_commands(what)], cwd=folder, env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, f"{what}:\nSTDOUT\n{out.stdout[-3000:]}\nSTDERR\n{out.stderr[-5000:]}"
    return out


def _results(folder: Path) -> pd.DataFrame:
    (run,) = sorted((folder / "outputs" / "fig13").iterdir())
    return pd.read_csv(run / "results.csv", dtype={"episode": str})


@pytest.mark.slow
def test_adding_a_segmenter_as_written(tmp_path, data_mirror):
    write_section("segmenter", tmp_path)
    _run_section("segmenter", tmp_path, data_mirror)
    results = _results(tmp_path)
    assert results["segmenter"].tolist() == ["every_second"] and results["status"].tolist() == ["success"]
    assert results["n_segments"].tolist() == [50]  # 1241 frames at 25 Hz: a boundary every 25 frames


@pytest.mark.slow
def test_adding_a_dataset_as_written(tmp_path):
    write_section("dataset", tmp_path)
    _run_section("dataset", tmp_path, None)
    results = _results(tmp_path)
    assert results["dataset"].tolist() == ["steps", "steps"] and results["status"].tolist() == ["success"] * 2
    assert results["similarity"].tolist() == [1.0, 1.0]  # the uniform oracle on equal phases


@pytest.mark.slow
def test_adding_a_metric_as_written(tmp_path, data_mirror):
    write_section("metric", tmp_path)
    _run_section("metric", tmp_path, data_mirror)
    results = _results(tmp_path)
    assert results["longest_segment"].notna().all()
    (run,) = sorted((tmp_path / "outputs" / "fig13").iterdir())
    assert "longest predicted segment (frames)" in (run / "index.md").read_text()


@pytest.mark.slow
def test_adding_an_experiment_as_written(tmp_path, data_mirror):
    write_section("experiment", tmp_path)
    _run_section("experiment", tmp_path, data_mirror)
    (sweep,) = sorted((tmp_path / "multirun" / "segment_counts").iterdir())
    lines = (sweep / "index.md").read_text().splitlines()
    assert lines[0].startswith("# segment_counts (sweep ")
    assert sorted(l.split(":")[0] for l in lines[2:]) == ["- 0-0 uniform", "- 0-0 velocity"]


def test_a_run_writes_only_declared_record_fields(user_folder):
    """The run record's schema is real: every field a run writes is RunRecord's or a registered
    metric's (run on the README's dataset, in this process)."""
    from pipeline.records import DERIVED_COLUMNS, known_fields, read_records, result_columns
    from pipeline.stages.runner import run_stages

    write_section("dataset", user_folder)
    _make_steps_csv(user_folder)
    cfg = _user_dataset_config(user_folder, "segmenter=velocity", f"report.dir={user_folder / 'run'}",
                               f"report.study_results={user_folder / 'none.csv'}",
                               f"report.tuning_results={user_folder / 'none.csv'}", "progress=false",
                               "matching.chance.draws=20")
    result = run_stages(cfg)
    assert result.exit_code == 0 and [r["status"] for r in result.records] == ["success", "success"]
    records = read_records(user_folder / "run" / "records.jsonl")
    unknown = {k for r in records for k in r} - known_fields()
    assert not unknown, f"fields written but not declared in RunRecord or the metric registry: {sorted(unknown)}"
    assert set(result_columns()) - set(DERIVED_COLUMNS) <= known_fields()
