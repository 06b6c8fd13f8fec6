"""Datasets: a manifest under datasets/ plus one parser class here turn files into Episodes.

A new dataset is one manifest (datasets/<name>.yaml: sources, checksums, episodes, and
``parser:`` the dotted name of its class) plus one module here with a subclass of
:class:`~pipeline.datasets.base.Dataset`, plus conf/dataset/<name>.yaml for Hydra. The manifest's
``parser`` is the one place that names the class: every conf/dataset/*.yaml builds through
:func:`load_dataset`, so a manifest given by path (``dataset.manifest=<path>``) brings its class.
"""

from __future__ import annotations

import importlib

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError
from pipeline.manifest import Manifest, load_manifest


def dataset_class(dotted: str, manifest=None) -> type[Dataset]:
    """The Dataset subclass a manifest's ``parser`` names (``module.Class``)."""
    module, _, cls = dotted.rpartition(".")
    try:
        found = getattr(importlib.import_module(module), cls) if module else None
    except (ImportError, AttributeError) as exc:
        found, cause = None, f"{type(exc).__name__}: {exc}"
    else:
        cause = "" if found is not None else "it is not module.Class"
    if isinstance(found, type) and issubclass(found, Dataset) and found.load is Dataset.load:
        found, cause = None, "it does not implement load(name); name a subclass that does"
    if not (isinstance(found, type) and issubclass(found, Dataset)):
        where = getattr(manifest, "path", None) or "the manifest"
        raise DataFormatError(where, f"parser: {dotted!r} is not a Dataset class "
                              f"({cause or 'not a subclass of pipeline.datasets.base.Dataset'}); name the "
                              "module.Class of the dataset's parser, importable from PYTHONPATH")
    return found


def load_dataset(manifest, **options) -> Dataset:
    """The dataset a manifest describes (a name, ``datasets/<name>.yaml``, or a path), built by
    the class its ``parser`` names. Every conf/dataset/*.yaml builds through this function.

    Keyword options go to the class (``mirror``, ``download_dir``, ``progress``, ...).
    """
    loaded = manifest if isinstance(manifest, Manifest) else load_manifest(manifest)
    return dataset_class(loaded.parser, loaded)(manifest=loaded, **options)


def load_episode(dataset: str, episode: str, **options) -> Episode:
    """Fetch, verify and parse one episode: ``load_episode("tum_kitchen", "0-0", mirror=...)``."""
    return load_dataset(dataset, **options).load(episode)


__all__ = ["Dataset", "Episode", "load_dataset", "load_episode", "dataset_class"]
