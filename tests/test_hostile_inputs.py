"""What a hostile or careless user meets, through the CLI: a manifest naming code to import, an
episode name YAML read as a number, a data stage whose every episode is damaged."""

from __future__ import annotations

import contextlib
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


@pytest.mark.parametrize("damage", ["mirror_file_cut_short", "download_far_beyond_its_pinned_size"])
def test_data_stage_with_every_episode_damaged_writes_its_table_and_fails(project, mocap6_dir, tmp_path, damage):
    """No selected episode can be loaded: from a mirror whose motion file is cut short, or from a
    server sending 200 MiB for it (the download stops at its pinned size and is not retried)."""
    mirror = tmp_path / "mirror"
    (mirror / "mocap6").mkdir(parents=True)
    for name in ("actions_per_tstep.csv", "metadata_per_seq.csv"):
        shutil.copyfile(mocap6_dir / name, mirror / "mocap6" / name)
    motion = "sensor_data_per_tstep.csv"
    (mirror / "mocap6" / motion).write_bytes((mocap6_dir / motion).read_bytes()[:1000])
    run = tmp_path / "run"
    args = ["stage=data", "dataset=mocap6", 'dataset.episodes=["13_29","13_30"]', f"hydra.run.dir={run}"]
    with contextlib.ExitStack() as stack:
        if damage == "mirror_file_cut_short":
            args.append(f"dataset.mirror={mirror}")
            reason = f"size mismatch for {motion}"
        else:
            from _http_server import PayloadServer

            payloads = {name: (mocap6_dir / name).read_bytes() for name in ("actions_per_tstep.csv",
                                                                           "metadata_per_seq.csv", motion)}
            server = stack.enter_context(PayloadServer(payloads))
            manifest = (PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text()
            for line in [l for l in manifest.splitlines() if l.strip().startswith("url: ")]:
                name = line.rsplit("/", 1)[1]
                manifest = manifest.replace(line, f"    url: {server.url('flood' if name == motion else 'good', name)}")
            (project / "mocap6.yaml").write_text(manifest)
            args += [f"dataset.manifest={project / 'mocap6.yaml'}", "dataset.mirror=null",
                     f"dataset.download_dir={tmp_path / 'downloads'}"]
            reason = f"{server.url('flood', motion)}: its pinned size is 372061 bytes, but the server announced"
        out = run_tumbench(project, args, mirror=mirror, check=False)
    assert out.returncode == 1, (out.stdout[-2000:], out.stderr[-2000:])
    assert "KeyError" not in out.stderr and "Traceback" not in out.stderr
    assert "every episode failed (2 of 2)" in out.stdout
    status = json.loads((run / "run.json").read_text())
    assert (status["stage"], status["status"], status["exit_code"]) == ("data", "failed", 1)
    assert status["episodes"] == {"data_error": 2, "loaded": 0}
    assert (run / "data.md").read_text().strip() in out.stdout
    table = pd.read_csv(run / "data.csv", dtype={"episode": str})
    assert table["episode"].tolist() == ["13_29", "13_30"] and set(table["motion"]) == {"ERROR"}
    assert table["note"].str.contains(reason, regex=False).all(), table["note"].tolist()
    assert "frames" in table.columns and table["frames"].isna().all()
    if damage == "download_far_beyond_its_pinned_size":
        assert [s.path for s in server.requests].count(f"/flood/{motion}") == 2  # once per episode, no retry
        left = sorted(p.name for p in (tmp_path / "downloads").rglob(f"{motion}*"))
        assert left == [f"{motion}.lock"], left  # no partial file (the lock stays, as for every download)
