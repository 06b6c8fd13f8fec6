"""Datasets: a manifest under datasets/ plus one parser class here turn files into Episodes.

A new dataset is one manifest (datasets/<name>.yaml: sources, checksums, episodes, and
``parser:`` the dotted name of its class) plus one module here with a subclass of
:class:`~pipeline.datasets.base.Dataset`, plus conf/dataset/<name>.yaml for Hydra. The manifest's
``parser`` is the one place that names the class: every conf/dataset/*.yaml builds through
:func:`load_dataset`, so a manifest given by path (``dataset.manifest=<path>``) brings its class.
A manifest never imports code: its ``parser`` is one of this package's classes, or a class of a
module the run already imports (a user's own, named in the config's ``imports``).
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

from pipeline.datasets.base import Dataset
from pipeline.episode import Episode
from pipeline.errors import DataFormatError
from pipeline.manifest import Manifest, load_manifest


def project_dataset_classes() -> dict[str, type[Dataset]]:
    """tumbench's own dataset classes, ``module.Class`` -> class: every subclass of
    :class:`~pipeline.datasets.base.Dataset` implementing ``load`` in a module of this package."""
    found = {}
    for info in pkgutil.iter_modules(__path__, prefix=f"{__name__}."):
        module = importlib.import_module(info.name)  # tumbench's own code
        for name, value in vars(module).items():
            if (isinstance(value, type) and issubclass(value, Dataset) and value.__module__ == info.name
                    and value.load is not Dataset.load):
                found[f"{info.name}.{name}"] = value
    return dict(sorted(found.items()))


def _importable_parser_module(dotted: str, where) -> str:
    """The module of ``dotted`` if a manifest may name it, checked before anything is imported:
    a module of this package (tumbench's own datasets), or one already imported, by the run's
    ``imports`` (a user's own dataset class) or by the calling program. A manifest is data, so
    what it names is never imported for it."""
    module = dotted.rpartition(".")[0]
    own = {info.name for info in pkgutil.iter_modules(__path__, prefix=f"{__name__}.")}
    if module in own or module in sys.modules:
        return module
    raise DataFormatError(
        where, f"parser: {dotted!r} is neither one of tumbench's dataset classes "
        f"({', '.join(project_dataset_classes())}) nor a class of a module the run imports; a manifest never "
        f"imports code. For a dataset class of your own, name its module in the run's imports "
        f"(imports=[{module or dotted}]) with its folder on PYTHONPATH, or fix the manifest's parser")


def dataset_class(dotted: str, manifest=None) -> type[Dataset]:
    """The Dataset subclass a manifest's ``parser`` names (``module.Class``).

    The module must be one of this package's (imported then: tumbench's own code) or already
    imported (a user's module named in the run's ``imports``); any other is refused before it is
    imported, with the allowed values (see :func:`_importable_parser_module`).
    """
    where = getattr(manifest, "path", None) or "the manifest"
    module = _importable_parser_module(dotted, where)
    cls = dotted.rpartition(".")[2]
    try:
        # vars(), not getattr(): a module's __getattr__ (PEP 562) may import more on a lookup.
        found = vars(importlib.import_module(module)).get(cls) if module else None
    except ImportError as exc:
        found, cause = None, f"{type(exc).__name__}: {exc}"
    else:
        cause = "" if found is not None else f"module {module!r} has no attribute {cls!r}"
    if isinstance(found, type) and issubclass(found, Dataset) and found.load is Dataset.load:
        found, cause = None, "it does not implement load(name); name a subclass that does"
    if not (isinstance(found, type) and issubclass(found, Dataset)):
        raise DataFormatError(where, f"parser: {dotted!r} is not a Dataset class "
                              f"({cause or 'not a subclass of pipeline.datasets.base.Dataset'}); name the "
                              "module.Class of the dataset's parser")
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


__all__ = ["Dataset", "Episode", "load_dataset", "load_episode", "dataset_class", "project_dataset_classes"]
