"""What a hostile or careless user meets, through the CLI: a manifest naming code to import, an
episode name YAML read as a number, a data stage whose every episode is damaged."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

from harness_utils import make_toy_project, run_tumbench
from pipeline import PROJECT_ROOT

pytestmark = pytest.mark.slow

MOCAP6 = ["dataset=mocap6", 'dataset.episodes=["13_29"]', "segmenter=uniform"]


@pytest.fixture()
def project(tmp_path):
    make_toy_project(tmp_path / "project")
    return tmp_path / "project"


def _mocap6_manifest(project, parser: str):
    path = project / "mocap6_copy.yaml"
    path.write_text((PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text().replace(
        "parser: pipeline.datasets.mocap6.Mocap6", f"parser: {parser}"))
    return path


@pytest.mark.parametrize("case", ["parser_imports_nothing", "episode_read_as_a_number"])
def test_a_bad_setting_is_named_with_what_to_do_before_anything_runs(project, data_mirror, case):
    if case == "parser_imports_nothing":
        # `this` prints the Zen of Python when it is imported: the manifest must not import it.
        manifest = _mocap6_manifest(project, "this.Nothing")
        args = [*MOCAP6, f"dataset.manifest={manifest}"]
        wanted = [str(manifest), "parser: 'this.Nothing'", "pipeline.datasets.mocap6.Mocap6", "imports=[this]"]
    else:
        args = ["dataset=mocap6", "dataset.episodes=[13_29]", "segmenter=uniform"]
        wanted = ["dataset.episodes", "1329", "13_29", """'dataset.episodes=["13_29"]'"""]
    out = run_tumbench(project, args, mirror=data_mirror, check=False)
    assert out.returncode == 2, (out.returncode, out.stdout[-2000:], out.stderr[-2000:])
    for text in wanted:
        assert text in out.stderr, (text, out.stderr[-2000:])
    assert "Beautiful is better than ugly" not in out.stdout + out.stderr
    assert "Traceback" not in out.stderr
    assert not (project / "outputs").exists()


def test_data_stage_with_every_episode_damaged_writes_its_table_and_fails(project, mocap6_dir, tmp_path):
    mirror = tmp_path / "mirror"
    (mirror / "mocap6").mkdir(parents=True)
    for name in ("actions_per_tstep.csv", "metadata_per_seq.csv"):
        shutil.copyfile(mocap6_dir / name, mirror / "mocap6" / name)
    # The motion file cut short: it fails verification, so no selected episode can be loaded.
    (mirror / "mocap6" / "sensor_data_per_tstep.csv").write_bytes(
        (mocap6_dir / "sensor_data_per_tstep.csv").read_bytes()[:1000])
    run = tmp_path / "run"
    out = run_tumbench(project, ["stage=data", "dataset=mocap6", 'dataset.episodes=["13_29","13_30"]',
                                 f"dataset.mirror={mirror}", f"hydra.run.dir={run}"], mirror=mirror, check=False)
    assert out.returncode == 1, (out.stdout[-2000:], out.stderr[-2000:])
    assert "KeyError" not in out.stderr and "Traceback" not in out.stderr
    assert "every episode failed (2 of 2)" in out.stdout
    status = json.loads((run / "run.json").read_text())
    assert (status["stage"], status["status"], status["exit_code"]) == ("data", "failed", 1)
    assert status["episodes"] == {"data_error": 2, "loaded": 0}
    assert (run / "data.md").read_text().strip() in out.stdout
    table = pd.read_csv(run / "data.csv", dtype={"episode": str})
    assert table["episode"].tolist() == ["13_29", "13_30"] and set(table["motion"]) == {"ERROR"}
    assert table["note"].str.contains("size mismatch for sensor_data_per_tstep.csv").all()
    assert "frames" in table.columns and table["frames"].isna().all()
