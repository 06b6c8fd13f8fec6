"""All 19 TUM Kitchen episodes through the real download -> verify -> parse -> FK -> episode path.

The published headerless motion files cannot be had here, so stand-ins of their exact shape are
built from the real poses_0-0.bvh (see ``synthetic_tum``) and served, with the real label files
and poses_0-0.bvh, by a local HTTP server; a test manifest pins them by their own git blob ids
(no size, no sha256), as the real manifest pins the real ones. No mirror is used.
"""

from __future__ import annotations

import hashlib

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from _http_server import PayloadServer
from pipeline import PROJECT_ROOT
from pipeline.errors import DataFormatError
from synthetic_tum import ROOT_SHIFT_MM, ROOT_ZROT, block_rows, block_table, git_blob, headerless_file, motion_lines

pytestmark = pytest.mark.realdata

SERVED_REAL = ("labels_train.csv", "labels_test.csv", "poses_0-0.bvh")


@pytest.fixture(scope="module")
def synthetic(tum_dir):
    """Payloads served: the real label files and poses_0-0.bvh, and the synthetic motion files."""
    blocks = block_table(tum_dir / "SOURCES.md")
    base = motion_lines(tum_dir / "poses_0-0.bvh")
    payloads = {name: (tum_dir / name).read_bytes() for name in SERVED_REAL}
    payloads["poses_train.bvh"] = headerless_file(base, blocks["labels_train.csv"], first_verbatim=True)
    payloads["poses_test.bvh"] = headerless_file(base, blocks["labels_test.csv"], first_verbatim=False,
                                                 wrap_first=True)
    # A train file whose 0-0 block differs from poses_0-0.bvh in one value (frame 499, channel 40).
    lines = payloads["poses_train.bvh"].decode().split("\n")
    fields = lines[499].split(" ")
    fields[39] = f"{float(fields[39]) + 0.5:g}"
    lines[499] = " ".join(fields)
    payloads["poses_train_bad.bvh"] = "\n".join(lines).encode()
    rows = {**block_rows(blocks["labels_train.csv"]), **block_rows(blocks["labels_test.csv"])}
    return payloads, rows, base


@pytest.fixture(scope="module")
def server(synthetic):
    with PayloadServer(synthetic[0]) as srv:
        yield srv


def write_manifest(folder: Path, server, payloads, *, train="poses_train.bvh", behaviour="good",
                   only_train_for_0_0=False) -> Path:
    """datasets/tum_kitchen.yaml with its five downloaded files served by ``server``."""
    raw = yaml.safe_load((PROJECT_ROOT / "datasets" / "tum_kitchen.yaml").read_text())
    for entry in raw["files"]:
        if entry["name"] in SERVED_REAL:
            entry["url"] = server.url("good", entry["name"])
        elif entry["name"] in ("poses_train.bvh", "poses_test.bvh"):
            served = train if entry["name"] == "poses_train.bvh" else entry["name"]
            entry["url"] = server.url(behaviour, served)
            entry["git_blob"] = git_blob(payloads[served])
            assert "size" not in entry and "sha256" not in entry  # blob id only, as for the real files
    if only_train_for_0_0:
        raw["episodes"][0]["poses"] = [p for p in raw["episodes"][0]["poses"] if p["file"] == "poses_train.bvh"]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tum_kitchen.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


@pytest.fixture()
def no_mirror(monkeypatch):
    monkeypatch.delenv("TUMBENCH_DATA_MIRROR", raising=False)


def _dataset(manifest, cache, **kw):
    from pipeline.datasets.tum_kitchen import TumKitchen

    return TumKitchen(manifest=str(manifest), download_dir=cache, progress=False, mirror=None, **kw)


def test_every_episode_has_motion_from_the_downloaded_headerless_files(synthetic, server, tmp_path, no_mirror):
    payloads, rows, base = synthetic
    server.reset()
    ds = _dataset(write_manifest(tmp_path / "m", server, payloads), tmp_path / "cache")
    bvh_positions = ds.get("0-0").motion  # from poses_0-0.bvh, cross-checked against poses_train.bvh
    for name in ds.episode_names():
        ep = ds.get(name)
        assert ep.motion is not None, (name, ep.motion_unavailable)
        assert ep.motion.shape == (len(ep.labels), 84) and np.isfinite(ep.X).all()
        src = ep.provenance["motion_source"]
        if name == "0-0":
            assert src["file"] == "poses_0-0.bvh" and src["skeleton"] == "poses_0-0.bvh (its own header)"
            assert src["cross_check"] == ["agrees with poses_train.bvh rows [0, 1241] to print precision "
                                          "(107967 values)"]
            continue
        file = "poses_test.bvh" if name in ("0-2", "0-4", "0-6", "0-8", "0-10", "0-11") else "poses_train.bvh"
        assert src["file"] == file and src["format"] == "headerless_bvh_motion"
        assert tuple(src["rows"]) == rows[name] and ep.provenance["rows"]["motion"]["rows"] == list(rows[name])
        assert src["skeleton"].startswith("poses_0-0.bvh (sha256:7e0cfa3a")
        # Pinned by git blob id only, verified against it; provenance records the measured sha256.
        assert ep.provenance["files"][file] == f"sha256:{hashlib.sha256(payloads[file]).hexdigest()}"
        subject_rule = [r for r in ep.provenance["rules"] if "performed by another person" in r]
        assert bool(subject_rule) == (name in ("0-11", "0-12")), name
    # Each big file was downloaded once, whatever the number of its episodes.
    got = [s.path.rsplit("/", 1)[1] for s in server.requests]
    assert got.count("poses_train.bvh") == 1 and got.count("poses_test.bvh") == 1
    # Forward kinematics with the reference skeleton: a block that is 0-0 moved by d in X gives
    # 0-0's positions moved by d in X (the root's X channel is a translation of the whole body).
    ep01 = ds.get("0-1")
    n = min(len(base), len(ep01.motion))
    shift = np.zeros(84)
    shift[0::3] = 2 * ROOT_SHIFT_MM
    np.testing.assert_allclose(ep01.motion.to_numpy()[:n], bvh_positions.to_numpy()[:n] + shift, atol=0.02)


def test_headerless_0_0_gives_the_positions_of_the_full_bvh(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    manifest = write_manifest(tmp_path / "m", server, payloads)
    from_bvh = _dataset(manifest, tmp_path / "c1").get("0-0")
    only = write_manifest(tmp_path / "m2", server, payloads, only_train_for_0_0=True)
    from_train = _dataset(only, tmp_path / "c2").get("0-0")
    assert from_train.provenance["motion_source"]["file"] == "poses_train.bvh"
    np.testing.assert_array_equal(from_train.X, from_bvh.X)


def test_two_sources_that_differ_are_an_error_naming_the_first_difference(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    ds = _dataset(write_manifest(tmp_path / "m", server, payloads, train="poses_train_bad.bvh"), tmp_path / "c")
    with pytest.raises(DataFormatError, match=r"first differ at frame 499 .*row 499 of poses_0-0.bvh, row 499 of "
                                              r"poses_train.bvh\), channel 40 \(") as info:
        ds.get("0-0")
    assert "poses_train.bvh" in str(info.value.path)
    assert _dataset(write_manifest(tmp_path / "m", server, payloads, train="poses_train_bad.bvh"), tmp_path / "c",
                    cross_check=False).get("0-0").has_motion


def test_corrupt_download_of_a_blob_only_file_is_rejected(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    ds = _dataset(write_manifest(tmp_path / "m", server, payloads, behaviour="corrupt"), tmp_path / "c")
    # A file that was downloaded but does not verify is a data error of the episode (never "no
    # motion", which is for a file that cannot be had), and nothing unverified stays in the cache.
    from pipeline.errors import FetchError

    with pytest.raises(FetchError, match="git blob id mismatch"):
        ds.get("0-1")
    assert not (tmp_path / "c" / "poses_train.bvh").exists()


def test_truncated_download_of_a_blob_only_file_is_resumed(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    server.reset()
    ds = _dataset(write_manifest(tmp_path / "m", server, payloads, behaviour="truncate-once"), tmp_path / "c")
    assert ds.get("0-2").has_motion
    ranges = [s.range for s in server.requests if s.path.endswith("/poses_test.bvh")]
    assert ranges[0] is None and ranges[1] == f"bytes={len(payloads['poses_test.bvh']) // 2}-"


def test_angles_unwrap_the_180_degree_seam(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    manifest = write_manifest(tmp_path / "m", server, payloads)
    angles = _dataset(manifest, tmp_path / "c", representation="angles").get("0-2")
    assert angles.motion.shape == (957, 87) and angles.provenance["representation"] == "angles"
    assert angles.provenance["motion_source"]["skeleton"] is None
    raw = np.loadtxt(payloads["poses_test.bvh"].decode().splitlines()[:957])[:, ROOT_ZROT]
    assert np.abs(np.diff(raw)).max() > 300  # the file crosses the seam ...
    zrot = angles.motion["BEC_Zrotation"].to_numpy()
    assert np.abs(np.diff(zrot)).max() < 20  # ... the representation does not
    np.testing.assert_allclose((zrot - raw + 180) % 360 - 180, 0, atol=1e-9)  # same angles, mod 360
    # Positions do not see the seam either: a rotation by 360 degrees is no rotation.
    positions = _dataset(manifest, tmp_path / "c").get("0-2").X
    assert np.abs(np.diff(positions, axis=0)).max() < 200


def test_skeleton_is_a_config_value(synthetic, server, tmp_path, tum_dir, no_mirror):
    payloads = synthetic[0]
    manifest = write_manifest(tmp_path / "m", server, payloads)
    text = (tum_dir / "poses_0-0.bvh").read_text()
    longer = tmp_path / "longer_bones.bvh"  # same joints and channels, the root's first child 100 mm further
    first_offset = text.index("OFFSET", text.index("JOINT"))
    end = text.index("\n", first_offset)
    x, y, z = (float(v) for v in text[first_offset:end].split()[1:4])
    longer.write_text(text[:first_offset] + f"OFFSET {x} {y} {z + 100}" + text[end:])
    default = _dataset(manifest, tmp_path / "c").get("0-1")
    other = _dataset(manifest, tmp_path / "c", skeleton=str(longer)).get("0-1")
    assert other.provenance["motion_source"]["skeleton"].startswith(f"{longer} (local file, sha256:")
    assert other.checksum != default.checksum  # the data checksum covers the skeleton
    assert default.provenance["files"]["poses_0-0.bvh"].startswith("sha256:7e0cfa3a")
    assert not np.allclose(other.X, default.X)
    np.testing.assert_array_equal(other.motion["BECX"], default.motion["BECX"])  # the root does not move
    bad = tmp_path / "bad_skeleton.bvh"
    bad.write_text(text.replace("Zrotation Xrotation Yrotation", "Xrotation Yrotation Zrotation", 1))
    with pytest.raises(DataFormatError, match="joints or channels differ"):
        _dataset(manifest, tmp_path / "c", skeleton=str(bad)).get("0-1")


def test_own_copy_with_another_checksum_is_used_and_marked_unverified(synthetic, server, tmp_path, no_mirror, caplog):
    from pipeline.fetch import sha256_file

    payloads = synthetic[0]
    mine = tmp_path / "my_poses_test.bvh"
    mine.write_bytes(payloads["poses_test.bvh"].replace(b"\n", b" \n", 5))  # re-exported: trailing blanks
    ds = _dataset(write_manifest(tmp_path / "m", server, payloads), tmp_path / "c",
                  local_files={"poses_test.bvh": str(mine)})
    ep = ds.get("0-4")
    assert ep.has_motion
    assert ep.provenance["unverified"] == {"poses_test.bvh": f"sha256:{sha256_file(mine)}"}
    assert ep.provenance["files"]["poses_test.bvh"] == f"sha256:{sha256_file(mine)}"
    assert "UNVERIFIED INPUT" in caplog.text and str(mine) in caplog.text
    assert "unverified" not in ds.get("0-1").provenance  # other files stay verified
    # The pinned bytes at a local path are verified, not marked.
    same = tmp_path / "same.bvh"
    same.write_bytes(payloads["poses_test.bvh"])
    ok = _dataset(write_manifest(tmp_path / "m", server, payloads), tmp_path / "c",
                  local_files={"poses_test.bvh": str(same)}).get("0-4")
    assert "unverified" not in ok.provenance


def test_an_own_copy_too_large_to_read_is_refused_by_name_and_size_before_it_is_hashed(synthetic, server, tmp_path,
                                                                                       no_mirror, monkeypatch):
    import pipeline.fetch

    huge = tmp_path / "huge.bvh"
    with open(huge, "wb") as fh:  # sparse: 6 GB on the file system, nothing written
        fh.truncate(6 * 10**9)
    monkeypatch.setattr(pipeline.fetch, "sha256_file", lambda path: pytest.fail(f"{path} was hashed"))
    ds = _dataset(write_manifest(tmp_path / "m", server, synthetic[0]), tmp_path / "c",
                  local_files={"poses_test.bvh": str(huge)})
    with pytest.raises(DataFormatError, match="the file is 6,000,000,000 bytes, more than the 536,870,912") as err:
        ds.get("0-4")
    assert str(huge) in str(err.value)


def test_running_out_of_memory_while_loading_an_episode_names_the_episode_and_its_files(synthetic, server, tmp_path,
                                                                                        no_mirror, monkeypatch):
    import pipeline.parsers.bvh_motion

    def no_memory(*args, **kwargs):
        raise MemoryError()

    monkeypatch.setattr(pipeline.parsers.bvh_motion, "read_bvh_motion", no_memory)
    ds = _dataset(write_manifest(tmp_path / "m", server, synthetic[0]), tmp_path / "c")
    with pytest.raises(MemoryError) as err:
        ds.get("0-4")
    assert "episode 0-4 of tum_kitchen" in str(err.value) and "poses_test.bvh" in str(err.value), str(err.value)


# -- the tumbench command on the synthetic files --------------------------------------------------

def _cli(project: Path, args: list[str], check=True):
    import preloaded
    from harness_utils import command

    env = dict(os.environ, MPLBACKEND="Agg", TUMBENCH_DATA_MIRROR="")
    base = ["dataset.progress=false", "progress=false", f"cache_dir={project / '.cache'}",
            f"dataset.download_dir={project / 'dl'}", "report.figures=false"]
    out = preloaded.run(command(base, args), cwd=project, env=env, timeout=900)
    if check and out.returncode != 0:
        raise AssertionError(f"tumbench failed ({out.returncode}):\n{out.stdout[-4000:]}\n{out.stderr[-6000:]}")
    return out


@pytest.mark.slow
def test_data_stage_shows_file_rows_and_skeleton_of_every_episode(synthetic, server, tmp_path):
    payloads, rows, _ = synthetic
    manifest = write_manifest(tmp_path / "m", server, payloads)
    out = _cli(tmp_path, ["stage=data", "dataset.episodes=null", f"dataset.manifest={manifest}"])
    lines = {line.split()[0]: line for line in out.stdout.splitlines() if line.strip() and line.split()[0] in rows}
    assert len(lines) == 19
    for name, (start, stop) in rows.items():
        file = "poses_0-0.bvh[0:1241]" if name == "0-0" else (
            f"poses_test.bvh[{start}:{stop}]" if name in ("0-2", "0-4", "0-6", "0-8", "0-10", "0-11")
            else f"poses_train.bvh[{start}:{stop}]")
        assert file in lines[name] and "poses_0-0.bvh" in lines[name].split(file)[1], lines[name]
    assert "agrees with poses_train.bvh rows [0, 1241] to print precision" in out.stdout
    bad = write_manifest(tmp_path / "bad", server, payloads, train="poses_train_bad.bvh")
    out = _cli(tmp_path, ["stage=data", "dataset.episodes=[0-0,0-1]", f"dataset.manifest={bad}"], check=False)
    assert out.returncode != 0
    assert "first differ at frame 499" in out.stdout and "ERROR" in out.stdout
    # Its folder says so too: run.json failed with the exit code, the table with the error's row.
    (failed,) = [json.loads(p.read_text()) for p in (tmp_path / "outputs").rglob("run.json")
                 if json.loads(p.read_text())["status"] == "failed"]
    assert (failed["stage"], failed["exit_code"], failed["episodes"]["data_error"]) == ("data", 1, 1)


@pytest.mark.slow
def test_fig13_runs_the_paper_episodes_with_motion(synthetic, server, tmp_path):
    """The paper's method (reduced sweep) on 0-0, 0-2, 0-11 and 0-12, all with motion."""
    payloads = synthetic[0]
    manifest = write_manifest(tmp_path / "m", server, payloads)
    mine = tmp_path / "my_poses_test.bvh"
    mine.write_bytes(payloads["poses_test.bvh"] + b"\n")
    from harness_utils import only_run_folder

    _cli(tmp_path, [f"dataset.manifest={manifest}", "dataset.episodes=[0-0,0-2,0-11,0-12]",
                    "segmenter.n_dims=[2]", "segmenter.k_max=8", "segmenter.n_jobs=1",  # the wiring, not parallel fits
                    f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}",
                    f"dataset.local_files={{poses_test.bvh: {mine}}}"])
    rep = only_run_folder(tmp_path)
    recs = {r["episode"]: r for r in map(json.loads, (rep / "records.jsonl").read_text().splitlines())}
    assert set(recs) == {"0-0", "0-2", "0-11", "0-12"}
    for name, r in recs.items():
        assert r["status"] == "success", (name, r.get("error"))
        assert r["n_segments"] >= 1 and r["similarity"] is not None
    index = (rep / "index.md").read_text()
    assert "motion from poses_test.bvh[6747:8557] (headerless_bvh_motion), positions, skeleton: poses_0-0.bvh" in index
    from pipeline.fetch import sha256_file

    assert f"UNVERIFIED INPUT: poses_test.bvh is a local copy with sha256:{sha256_file(mine)}" in index
    import pandas as pd

    verified = pd.read_csv(rep / "results.csv", dtype={"episode": str}).set_index("episode")["data_verified"]
    assert not verified["0-2"] and verified["0-0"] and verified["0-12"]   # 0-2 reads the local copy
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = client.get_experiment_by_name("tumbench/fig13")
    children = {r.data.tags["episode"]: r for r in client.search_runs([exp.experiment_id])
                if r.data.tags.get("tumbench.kind") == "child"}
    assert children["0-2"].data.tags["unverified_input"] == f"poses_test.bvh sha256:{sha256_file(mine)}"
    assert "unverified_input" not in children["0-12"].data.tags
    (parent,) = [r for r in client.search_runs([exp.experiment_id]) if r.data.tags.get("tumbench.kind") == "parent"]
    assert parent.data.tags["unverified_input"] == f"poses_test.bvh sha256:{sha256_file(mine)}"


@pytest.mark.slow
def test_angles_representation_runs_on_real_0_0(data_mirror, tmp_path):
    """`tumbench dataset.representation=angles` on the real poses_0-0.bvh (reduced sweep)."""
    from harness_utils import make_toy_project, only_run_folder, run_tumbench

    make_toy_project(tmp_path)
    run_tumbench(tmp_path, ["dataset.representation=angles", "dataset.episodes=[0-0]", "segmenter.n_dims=[2]",
                            "segmenter.k_max=10", "segmenter.n_jobs=1"], mirror=data_mirror)
    rep = only_run_folder(tmp_path)
    (rec,) = map(json.loads, (rep / "records.jsonl").read_text().splitlines())
    assert rec["status"] == "success" and rec["provenance"]["representation"] == "angles"
    assert rec["provenance"]["motion_source"]["skeleton"] is None
    assert "motion from poses_0-0.bvh[0:1241] (bvh), angles, skeleton: none (angles)" in (rep / "index.md").read_text()


def test_frame_index_column_of_a_users_copy_is_dropped_and_recorded(synthetic, server, tmp_path, no_mirror):
    payloads = synthetic[0]
    lines = payloads["poses_test.bvh"].decode().splitlines()
    mine = tmp_path / "indexed.bvh"
    mine.write_text("\n".join(f"{i} {line}" for i, line in enumerate(lines)) + "\n")
    manifest = write_manifest(tmp_path / "m", server, payloads)
    ep = _dataset(manifest, tmp_path / "c", local_files={"poses_test.bvh": str(mine)}).get("0-4")
    reference = _dataset(manifest, tmp_path / "c2").get("0-4")
    np.testing.assert_array_equal(ep.X, reference.X)
    assert "poses_test.bvh: a leading frame-index column (counting from 0) was dropped" in ep.provenance["rules"]
    with pytest.raises(ValueError, match="dataset.skeleton"):
        _dataset(manifest, tmp_path / "c", skeleton="no_such_skeleton.bvh")
