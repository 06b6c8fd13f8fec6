"""How a dataset is named and built: the manifest's `parser` is the one place naming its class,
and the download folder's renamed key still works under its old name."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from pipeline import PROJECT_ROOT
from pipeline.datasets import load_dataset
from pipeline.datasets.tum_kitchen import TumKitchen
from pipeline.errors import DataFormatError

CONF = PROJECT_ROOT / "conf" / "dataset"


@pytest.mark.parametrize("conf", sorted(CONF.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_dataset_config_builds_through_its_manifest(conf, tmp_path):
    """No conf/dataset file names a class: the manifest's parser decides, also for a manifest
    given by path."""
    raw = yaml.safe_load(conf.read_text())
    assert raw["_target_"] == "pipeline.datasets.load_dataset"
    ds = load_dataset(raw["manifest"], mirror=False, download_dir=tmp_path, progress=False)
    assert f"{type(ds).__module__}.{type(ds).__name__}" == ds.manifest.parser  # these name the defining module
    copy = tmp_path / "copy.yaml"
    copy.write_text((PROJECT_ROOT / "datasets" / f"{raw['manifest']}.yaml").read_text())
    assert type(load_dataset(str(copy), mirror=False, download_dir=tmp_path, progress=False)) is type(ds)


def test_a_manifest_naming_no_dataset_class_is_an_error_naming_file_and_key(tmp_path):
    for parser, why in (("no_such_module.Reader", "imports=[no_such_module]"), ("pathlib.Path", "not a subclass"),
                        ("pipeline.datasets.base.Dataset", "does not implement load")):
        bad = tmp_path / "bad.yaml"
        bad.write_text((PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text().replace(
            "parser: pipeline.datasets.mocap6.Mocap6", f"parser: {parser}"))
        with pytest.raises(DataFormatError) as err:
            load_dataset(str(bad), mirror=False)
        assert str(bad) in str(err.value) and f"parser: {parser!r}" in str(err.value) and why in str(err.value)


def test_an_old_style_config_listing_cache_dir_null_is_not_a_rename(tmp_path, recwarn):
    """A conf/dataset file of the older kind has `cache_dir: null`: that says nothing, so neither a
    warning nor a conflict with download_dir."""
    ds = TumKitchen(cache_dir=None, download_dir=tmp_path / "dl", mirror=False)
    assert ds.download_dir == tmp_path / "dl"
    assert not [w for w in recwarn if issubclass(w.category, FutureWarning)]
    from conftest import compose_config
    from pipeline.validation import apply_renamed_keys

    cfg = apply_renamed_keys(compose_config("dataset.cache_dir=null", f"dataset.download_dir={tmp_path}",
                                            f"cache_dir={tmp_path}"))
    assert cfg.dataset.download_dir == str(tmp_path) and cfg.dataset.cache_dir == "renamed"


def test_the_old_name_of_download_dir_still_works_and_says_so(tmp_path):
    with pytest.warns(FutureWarning, match="dataset.cache_dir is renamed dataset.download_dir"):
        old = TumKitchen(cache_dir=str(tmp_path / "dl"), mirror=False, progress=False)
    assert old.download_dir == Path(tmp_path / "dl")
    assert TumKitchen(download_dir=tmp_path / "dl", mirror=False).download_dir == old.download_dir
    with pytest.raises(ValueError, match="give only dataset.download_dir"):
        TumKitchen(cache_dir=str(tmp_path / "a"), download_dir=tmp_path / "b", mirror=False)


def test_a_config_with_the_old_download_key_runs_and_both_keys_are_refused(tmp_path, caplog):
    from conftest import compose_config
    from pipeline.errors import ConfigError
    from pipeline.validation import _check_dataset, apply_renamed_keys

    cfg = compose_config(f"dataset.cache_dir={tmp_path / 'dl'}", "dataset.mirror=null", f"cache_dir={tmp_path}")
    with caplog.at_level("WARNING", logger="tumbench"):  # a tumbench warning, before any work
        assert _check_dataset(cfg).download_dir == tmp_path / "dl"
    assert "TumKitchen: dataset.cache_dir is renamed dataset.download_dir" in caplog.text
    # After validation the run's config names the key that is used: records, config.yaml, MLflow.
    moved = apply_renamed_keys(cfg)
    assert moved.dataset.download_dir == str(tmp_path / "dl") and moved.dataset.cache_dir == "renamed"
    both = compose_config(f"dataset.cache_dir={tmp_path / 'a'}", f"dataset.download_dir={tmp_path / 'b'}",
                          "dataset.mirror=null", f"cache_dir={tmp_path}")
    with pytest.raises(ConfigError, match="dataset.cache_dir: .*give only dataset.download_dir"):
        _check_dataset(both)


@pytest.mark.parametrize("parser", ["Reader", "''", "[1, 2]", "null"])
def test_a_parser_that_is_not_a_dotted_name_is_refused_by_the_manifest_reader(tmp_path, parser):
    from pipeline.manifest import load_manifest

    bad = tmp_path / "bad.yaml"
    bad.write_text((PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text().replace(
        "parser: pipeline.datasets.mocap6.Mocap6", f"parser: {parser}"))
    with pytest.raises(DataFormatError, match="top-level 'parser' is .*module.Class") as err:
        load_manifest(bad)
    assert str(bad) in str(err.value)


def test_a_target_class_that_disagrees_with_the_manifests_parser_is_a_bad_setting(tmp_path):
    from conftest import compose_config
    from pipeline.errors import ConfigError
    from pipeline.validation import _check_dataset

    cfg = compose_config("dataset._target_=pipeline.datasets.mocap6.Mocap6", "dataset.mirror=null",
                         f"cache_dir={tmp_path}")
    with pytest.raises(ConfigError, match="dataset._target_: builds pipeline.datasets.mocap6.Mocap6, but the "
                                          "manifest .*tum_kitchen.yaml names parser: pipeline.datasets.tum_kitchen"):
        _check_dataset(cfg)
    old_style = compose_config("dataset._target_=pipeline.datasets.tum_kitchen.TumKitchen", "dataset.mirror=null",
                               f"cache_dir={tmp_path}")
    assert type(_check_dataset(old_style)).__name__ == "TumKitchen"  # agreeing: fine


def test_the_download_deadline_is_a_dataset_option_that_reaches_the_fetcher(tmp_path, monkeypatch):
    import pipeline.fetch

    seen = {}

    def fake_fetch(source, **kw):
        seen.update(kw)
        return tmp_path / source.name, {"sha256": "0" * 64}

    monkeypatch.setattr(pipeline.fetch, "fetch_verified", fake_fetch)
    TumKitchen(mirror=False, download_dir=tmp_path, download_deadline_s=7).fetch("labels_train.csv")
    assert seen["deadline"] == 7
    TumKitchen(mirror=False, download_dir=tmp_path, download_deadline_s=None).fetch("labels_train.csv")
    assert seen["deadline"] is None
    assert TumKitchen(mirror=False).download_deadline_s == pipeline.fetch.DEFAULT_DEADLINE_S
    with pytest.raises(ValueError, match="dataset.download_deadline_s must be a number of seconds > 0"):
        TumKitchen(mirror=False, download_deadline_s=-1)


def test_a_parser_may_name_a_class_where_a_package_re_exports_it(tmp_path, monkeypatch):
    """The check that _target_ and parser agree compares classes, not their dotted names."""
    from conftest import compose_config
    from pipeline.validation import _check_dataset, import_user_modules

    (tmp_path / "reexport.py").write_text("from pipeline.datasets.mocap6 import Mocap6  # noqa: F401\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "reexport", raising=False)
    copy = tmp_path / "mocap6_copy.yaml"
    copy.write_text((PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text().replace(
        "parser: pipeline.datasets.mocap6.Mocap6", "parser: reexport.Mocap6"))
    cfg = compose_config("dataset=mocap6", f"dataset.manifest={copy}", "dataset.mirror=null", f"cache_dir={tmp_path}",
                         "imports=[reexport]")
    assert import_user_modules(cfg) == ["reexport"]  # what a run does first
    assert type(_check_dataset(cfg)).__name__ == "Mocap6"
    monkeypatch.delitem(sys.modules, "reexport")


def test_a_manifest_never_imports_the_module_its_parser_names(tmp_path, monkeypatch):
    """A parser outside tumbench's datasets is refused before its module is imported, with the
    allowed classes and the rule; named in the run's imports, the same module is a dataset class."""
    from pipeline.datasets import project_dataset_classes

    (tmp_path / "loud.py").write_text(
        "import pathlib\npathlib.Path(__file__).with_name('imported').touch()\n"
        "from pipeline.datasets.mocap6 import Mocap6 as Loud  # noqa: F401\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "loud", raising=False)
    bad = tmp_path / "loud.yaml"
    bad.write_text((PROJECT_ROOT / "datasets" / "mocap6.yaml").read_text().replace(
        "parser: pipeline.datasets.mocap6.Mocap6", "parser: loud.Loud"))
    for parser in ("loud.Loud", "this.Nothing"):
        bad.write_text(bad.read_text().replace("parser: loud.Loud", f"parser: {parser}"))
        with pytest.raises(DataFormatError) as err:
            load_dataset(str(bad), mirror=False)
        module = parser.split(".")[0]
        assert module not in sys.modules and not (tmp_path / "imported").exists()
        assert str(bad) in str(err.value) and f"parser: {parser!r}" in str(err.value)
        assert all(name in str(err.value) for name in project_dataset_classes())
        assert f"imports=[{module}]" in str(err.value)
        bad.write_text(bad.read_text().replace(f"parser: {parser}", "parser: loud.Loud"))
    import loud  # noqa: F401  (what the run's imports=[loud] does)

    assert (tmp_path / "imported").exists() and type(load_dataset(str(bad), mirror=False)).__name__ == "Mocap6"
    monkeypatch.delitem(sys.modules, "loud")


def test_an_empty_episode_selection_is_refused_not_read_as_every_episode(tmp_path):
    """episodes=[] selects nothing: an error (null selects every episode), also from Python."""
    with pytest.raises(ValueError, match="empty"):
        load_dataset("mocap6", mirror=False, download_dir=tmp_path, progress=False, episodes=[])
    assert len(load_dataset("mocap6", mirror=False, download_dir=tmp_path, progress=False).episode_names()) == 6
