"""dataset=tssb: the parser of the series and desc.txt, the episodes, and episode metadata that a
segmenter parameter reads (``episode:<key>``)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from harness_utils import make_toy_project, only_run_folder, run_tumbench
from pipeline import PROJECT_ROOT
from pipeline.episode import Episode, MetadataError, metadata_references, resolve_metadata
from pipeline.errors import ConfigError, DataFormatError
from pipeline.parsers.tssb import check_change_points, parse_description, parse_series
from test_validation import _config, _no_hydra_config_after  # noqa: F401  (the fixture resets Hydra)

MANIFEST = PROJECT_ROOT / "datasets" / "tssb.yaml"


# --- the parser, directly ------------------------------------------------------------------------


@pytest.mark.parametrize("parse, text, where, what", [
    *((parse_description, text, where, what) for text, where, what in [
        ("A,10,5\nB\n", "line 2, column 'window_size'", "series 'B' has no window size"),
        ("A,10,5\nB,,7\n", "line 2, column 'window_size'", "series 'B' has no window size"),
        ("A,ten,5\n", "line 1, column 'window_size'", "'ten' is not a whole number"),
        ("A,10,5,x\n", "line 1, column 'cp2'", "'x' is not a whole number"),
        ("A,10,5.5\n", "line 1, column 'cp1'", "'5.5' is not a whole number"),
        ("A,10,50,40\n", "line 1, column 'cp2'", "change point 40 of series 'A' follows 50"),
        ("A,10,50,50\n", "line 1, column 'cp2'", "follows 50: change points must be strictly increasing"),
        ("A,10,0,40\n", "line 1, column 'cp1'", "outside the series"),
        ("A,0,40\n", "line 1, column 'window_size'", "window size 0 of series 'A' must be >= 1"),
        ("A,10,5\nA,10,6\n", "line 2", "series 'A' is described twice (first on line 1)"),
        ("A,10,5\n\nB,10,5\n", "line 2", "the line has no series name"),
        ("", "line 1", "the file is empty"),
    ]),
    *((parse_series, text, where, what) for text, where, what in [
        ("1.0\n2.5\nabc\n4\n", "line 3, column 'value'", "'abc' is not a number"),
        ("1.0\nnan\n", "line 2, column 'value'", "is not a finite number (NaN)"),
        ("1.0\n-inf\n3\n", "line 2, column 'value'", "is not a finite number (infinity)"),
        ("1.0\n2 3\n", "line 2", "expected 1 values, found 2"),
        ("\n\n", "line 1", "the series is empty"),
    ]),
])
def test_bad_input_is_named_by_file_line_and_column(tmp_path, parse, text, where, what):
    path = tmp_path / "input.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError) as err:
        parse(path)
    assert str(err.value).startswith(f"{path}, {where}: "), str(err.value)
    assert what in str(err.value)


def test_description_lines_and_trailing_newline(tmp_path):
    path = tmp_path / "desc.txt"
    path.write_text("A,10,5,9\nB,20\n\n")
    got = parse_description(path)
    assert list(got) == ["A", "B"]
    assert (got["A"].window_size, got["A"].change_points, got["A"].line) == (10, (5, 9), 1)
    assert got["B"].change_points == () and got["B"].line == 2
    series = tmp_path / "S.txt"
    series.write_text("1.5\n-2e0\n\n")
    assert parse_series(series).tolist() == [1.5, -2.0]


def test_change_point_outside_the_series_names_the_description_line(tmp_path):
    path = tmp_path / "desc.txt"
    path.write_text("A,10,5\nB,10,3,8\n")
    desc = parse_description(path)["B"]
    check_change_points(path, desc, 9, "datasets/B.txt")  # 8 < 9: inside
    with pytest.raises(DataFormatError, match=r"desc.txt, line 2, column 'cp2': change point 8 of series 'B' is "
                       r"outside the series: datasets/B.txt has 8 values, so a change point must lie in \[1, 7\]"):
        check_change_points(path, desc, 8, "datasets/B.txt")


# --- episode metadata ------------------------------------------------------------------------------


def _episode(**metadata) -> Episode:
    return Episode(dataset="d", name="e", fps=1.0, labels=None, metadata=metadata)


def test_metadata_references_are_replaced_per_episode_and_a_missing_key_is_named():
    params = {"_target_": "x.Y", "window_size": "episode:window_size", "k": 3, "note": "episodes"}
    assert metadata_references(params) == {"window_size": "window_size"}
    assert resolve_metadata(params, _episode(window_size=50)) == {**params, "window_size": 50}
    assert params["window_size"] == "episode:window_size", "the caller's mapping changed"
    with pytest.raises(MetadataError, match=r"segmenter.window_size=episode:window_size: episode d/e has no "
                       r"metadata 'window_size' \(it has: n_segments\)"):
        resolve_metadata(params, _episode(n_segments=2))


def test_the_segment_stage_fits_and_keys_with_the_episodes_value(tmp_path):
    from pipeline.cache import StageCache
    from pipeline.stages.segment import run_segment_stage

    cfg = OmegaConf.create({"_target_": "pipeline.segmenters.uniform.UniformSegmenter",
                            "n_segments": "episode:n_segments"})
    motion = __import__("pandas").DataFrame({"value": np.arange(30.0)})
    cache = StageCache(tmp_path, "segment")
    recs = [run_segment_stage(Episode("d", "e", 1.0, None, motion, metadata={"n_segments": k}), cfg, cache)
            for k in (3, 5, 3)]
    assert [r.status for r in recs] == ["success"] * 3, [r.error for r in recs]
    assert [len(r.boundaries) for r in recs] == [2, 4, 2]
    assert [r.params["n_segments"] for r in recs] == [3, 5, 3]
    assert recs[0].key != recs[1].key and recs[2].cached and recs[2].key == recs[0].key


@pytest.mark.parametrize("overrides, key", [
    (["dataset=tssb", "segmenter=uniform", "segmenter.n_segments=episode:n_segment"], "segmenter.n_segments"),
    (["dataset=mocap6", "segmenter=uniform", "segmenter.n_segments=episode:n_segments"], "segmenter.n_segments"),
])
def test_validation_refuses_metadata_the_dataset_does_not_declare(tmp_path, overrides, key):
    from pipeline.validation import validate_config

    with pytest.raises(ConfigError) as err:
        validate_config(_config(tmp_path, *overrides))
    assert err.value.key == key
    assert "names episode metadata that dataset" in str(err.value) and "provides" in str(err.value)
    validate_config(_config(tmp_path, "dataset=tssb", "segmenter=uniform", "segmenter.n_segments=episode:n_segments"))


# --- the manifest and the dataset on the real files ------------------------------------------------------

COMMIT = "e0c7a1f6cee6874e60cbacd3b8601f2de259606e"


def test_the_manifest_pins_every_file_at_the_benchmarks_commit():
    from pipeline.manifest import load_manifest

    manifest = load_manifest("tssb")
    base = f"https://raw.githubusercontent.com/ermshaua/time-series-segmentation-benchmark/{COMMIT}/tssb/"
    assert all(f.url == base + name and f.sha256 and f.git_blob and f.size for name, f in manifest.files.items())
    series = [e.extra["series"] for e in manifest.episodes.values()]
    assert len(manifest.episodes) == 75 and series == [f"datasets/{n}.txt" for n in manifest.episodes]
    assert sorted(manifest.files) == sorted([*series, manifest.meta["desc_file"]])
    assert set(manifest.meta["episode_metadata"]) == {"window_size", "n_segments", "n_change_points"}


# --- the dataset on the real files -----------------------------------------------------------------------


def test_every_series_loads_with_its_reference_and_metadata(tssb_dir):
    from evaluation.segments import reference_segments
    from pipeline.datasets import load_dataset

    dataset = load_dataset("tssb", mirror=tssb_dir, progress=False)
    desc = {line.split(",")[0]: line.split(",") for line in (tssb_dir / "datasets" / "desc.txt").read_text().splitlines()}
    assert dataset.episode_names() == list(desc)  # all 75, in desc.txt's order
    for name in ("Chinatown", "Adiac"):
        ep = dataset.get(name)
        cps = [int(c) for c in desc[name][2:]]
        values = np.loadtxt(tssb_dir / "datasets" / f"{name}.txt")
        assert ep.X.shape == (len(values), 1) and np.array_equal(ep.X[:, 0], values)
        ref = reference_segments(ep.labels, dataset.reference_streams, 1)
        assert ref.all.boundaries.tolist() == cps and ref.all.ends[-1] == len(values)
        assert ep.metadata == {"window_size": int(desc[name][1]), "n_segments": len(cps) + 1,
                               "n_change_points": len(cps)}
        assert ep.fps == 1.0 and ep.provenance["files"][f"datasets/{name}.txt"].startswith("sha256:")


def _damaged_copy(tmp_path: Path, tssb_dir: Path, names: list[str], damage: dict, remove=()) -> tuple[Path, Path]:
    """A mirror holding desc.txt and ``names``' series, with ``damage`` ({file: bytes -> bytes})
    applied and ``remove`` left out, and a manifest re-pinned to the damaged bytes (so the parser,
    not the checksum, meets them)."""
    mirror = tmp_path / "mirror"
    (mirror / "tssb" / "datasets").mkdir(parents=True)
    manifest = yaml.safe_load(MANIFEST.read_text())
    for rel in ["datasets/desc.txt", *(f"datasets/{n}.txt" for n in names)]:
        if rel in remove:
            continue
        data = (tssb_dir / rel).read_bytes()
        if rel in damage:
            data = damage[rel](data)
            entry = next(f for f in manifest["files"] if f["name"] == rel)
            entry.update(size=len(data), sha256=hashlib.sha256(data).hexdigest(),
                         git_blob=hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest())
        (mirror / "tssb" / rel).write_bytes(data)
    path = tmp_path / "tssb.yaml"
    path.write_text(yaml.safe_dump(manifest, sort_keys=False))
    return mirror, path


def _replace_line(number: int, new: bytes):
    def edit(data: bytes) -> bytes:
        lines = data.split(b"\n")
        lines[number - 1] = new if not callable(new) else new(lines[number - 1])
        return b"\n".join(lines)
    return edit


@pytest.mark.slow
@pytest.mark.parametrize("damage, remove, expected", [
    # One run, four series, four kinds of bad input: each a data error naming file and line.
    ({"datasets/Chinatown.txt": _replace_line(7, b"12,5"),
      "datasets/TwoLeadECG.txt": _replace_line(3, b"nan"),
      "datasets/desc.txt": _replace_line(7, lambda line: line + b",99999")},  # CBF is line 7
     ("datasets/ECGFiveDays.txt",),
     {"Chinatown": "datasets/Chinatown.txt, line 7, column 'value': '12,5' is not a number",
      "TwoLeadECG": "datasets/TwoLeadECG.txt, line 3, column 'value': value 'nan' is not a finite number",
      "CBF": "desc.txt, line 7, column 'cp3': change point 99999 of series 'CBF' is outside the series",
      "ECGFiveDays": "datasets/ECGFiveDays.txt is not in the data mirror"}),
    # A description line without a window size: the whole file is refused, every series names it.
    ({"datasets/desc.txt": _replace_line(7, b"CBF")}, (),
     {n: "desc.txt, line 7, column 'window_size': series 'CBF' has no window size"
      for n in ("Chinatown", "TwoLeadECG", "CBF", "ECGFiveDays")}),
])
def test_bad_inputs_through_the_cli_are_data_errors_naming_file_and_line(tmp_path, tssb_dir, damage, remove, expected):
    project = tmp_path / "project"
    make_toy_project(project)
    names = sorted(expected)
    mirror, manifest = _damaged_copy(tmp_path, tssb_dir, names, damage, remove)
    out = run_tumbench(project, ["dataset=tssb", f"dataset.manifest={manifest}", f"dataset.mirror={mirror}",
                                 f"dataset.episodes=[{','.join(names)}]", "segmenter=toy"], mirror=mirror, check=False)
    assert out.returncode == 1, out.stdout[-2000:] + out.stderr[-3000:]  # every episode failed
    records = {r["episode"]: r for r in map(json.loads, (only_run_folder(project) / "records.jsonl")
                                            .read_text().splitlines())}
    for name, message in expected.items():
        assert records[name]["status"] == "data_error", records[name]
        assert message in records[name]["error"], (name, records[name]["error"])
