"""One pass over the whole configuration before any work: every value a run will use is checked.

A setting that would fail later (after minutes of fitting, in the report stage) or, worse,
silently run as something else (``matching.tolerance=1.5`` as 1) fails here instead, with the
key's name, the value and what is allowed. :func:`validate_config` builds the dataset (manifest,
episode names, options) and the segmenter (its class must import and accept every parameter),
resolves the reference streams against the manifest's label streams, and type- and range-checks
every value of ``matching``, ``dataset``, ``report``, ``tracking``, ``experiment`` and the top-level
keys, each against bounds that say what is sensible (seeds in numpy's ``[0, 2**32 - 1]``, a
figure resolution in ``[10, 1200]`` dpi, a count of frames at most ``MAX_FRAMES``, ...: every
integer has a maximum, every float a finite range). Paths are checked for what they will be used
as: a folder that can be made (not a device, not on /proc), a regular file (``local_files``, the
study table, read as the report reads it), an MLflow store (``tracking.uri``: an SQLite file that
is new or MLflow's, read only; a server that answers one short connection). It writes nothing. :func:`checked_keys` lists the
keys one pass reads, so a test can hold every key of the composed config to a check.

Keys appended with ``+key=value`` that nothing reads (a typo such as ``+matchin.tolerance=3``)
are reported as warnings, with the nearest known key.
"""

from __future__ import annotations

import contextvars
import difflib
import logging
import math
import os
import re
import warnings
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from pipeline import PROJECT_ROOT
from pipeline.errors import ConfigError, DataFormatError
from pipeline.segmenters._common import MAX_FRAMES, MAX_SEED

log = logging.getLogger("tumbench")

#: Names that become folder names (experiment names): no separators, no leading dot.
SAFE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}$")

#: Mappings whose keys are open by design (an appended key there is read, not a typo).
_OPEN_PREFIXES = ("hydra.", "experiment.episodes.", "experiment.variants.", "experiment.tssb.methods.", "segmenter.",
                  "dataset.local_files")


#: Figure resolutions: below 10 dpi nothing is legible; above 1200 a figure takes hundreds of MB.
DPI_RANGE = (10, 1200)
#: Most random draws of a chance control: 10 001 already bound any [0, 1] metric's standard error
#: by 0.5 points (evaluation.controls); more cost time and buy no precision that shows.
MAX_CHANCE_DRAWS = 100_000
#: Every integer key has a maximum and every float a finite range (a huge value is a bad setting
#: here, not an overflow after the work): a frame count at most MAX_FRAMES (segmenters._common);
#: a stride above 10 000 frames keeps a handful of frames of any episode.
MAX_STRIDE = 10_000
#: Seconds of one episode's segmentation or of one download: a week is longer than any.
MAX_SECONDS = 7 * 24 * 3600
#: Settings per segmenter of a tuning sweep: each is a run over every episode.
MAX_SETTINGS = 100_000

#: The keys read by the running pass (:func:`checked_keys`), else None.
_READ: contextvars.ContextVar[set | None] = contextvars.ContextVar("tumbench_validation_read", default=None)


def _value(cfg, key: str):
    read = _READ.get()
    if read is not None:
        read.add(key)
    try:
        return OmegaConf.select(cfg, key, throw_on_missing=True)
    except Exception as exc:  # an interpolation that does not resolve
        raise ConfigError(key, f"cannot be resolved: {exc}") from None


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def check_int(cfg, key: str, *, minimum: int, maximum: int, optional: bool = False, what: str = "") -> None:
    """``key`` must hold an integer (not 1.5, not 'abc', not true) in ``[minimum, maximum]``: both
    bounds are required, so that no integer key is without a maximum that says what is sensible."""
    v = _value(cfg, key)
    if v is None and optional:
        return
    allowed = f"an integer in [{minimum}, {maximum}]" + (f" ({what})" if what else "") + (", or null" if optional else "")
    if not _is_int(v):
        raise ConfigError(key, f"got {v!r} ({type(v).__name__}); it must be {allowed}")
    if not minimum <= v <= maximum:
        raise ConfigError(key, f"got {v}; it must be {allowed}")


def check_number(cfg, key: str, *, low: float, high: float, open_low: bool = False, open_high: bool = False,
                 optional: bool = False, what: str = "") -> None:
    """``key`` must hold a finite number (not 'abc', not true, not nan) in the interval from
    ``low`` to ``high``, each end excluded when ``open_low`` / ``open_high``."""
    v = _value(cfg, key)
    if v is None and optional:
        return
    interval = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
    allowed = f"a number in {interval}" + (f" ({what})" if what else "") + (", or null" if optional else "")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(key, f"got {v!r}; it must be {allowed}")
    if v < low or v > high or (open_low and v == low) or (open_high and v == high):
        raise ConfigError(key, f"got {v!r}; it must be {allowed}")


def check_text(cfg, key: str, *, optional: bool = False, what: str = "a text", path: bool = False) -> None:
    """``key`` must hold a non-empty string (a path, a name), or null when ``optional``; a
    ``path`` not beginning with ``~`` (:func:`pipeline.run_folder.check_not_home_shorthand`)."""
    from pipeline.run_folder import check_not_home_shorthand

    v = _value(cfg, key)
    if v is None and optional:
        return
    if not isinstance(v, str) or not v.strip():
        raise ConfigError(key, f"got {v!r}; it must be {what}" + (", or null" if optional else ""))
    if path:
        check_not_home_shorthand(key, v)


def _check_list_of(cfg, key: str, choices, *, optional: bool = False) -> None:
    """``key`` must hold a list of values of ``choices`` (null when ``optional``)."""
    values = _value(cfg, key)
    if values is None and optional:
        return
    if not (OmegaConf.is_list(values) or isinstance(values, (list, tuple))):
        raise ConfigError(key, f"got {values!r}; it must be a list of {', '.join(choices)}" +
                          (", or null" if optional else ""))
    for i, v in enumerate(values):
        if v not in choices:
            raise ConfigError(f"{key}[{i}]", f"got {v!r}; choose from {', '.join(choices)}")


def _check_mapping(cfg, key: str, *, optional: bool = True, what: str = "a mapping") -> None:
    v = _value(cfg, key)
    if v is None and optional:
        return
    if not (OmegaConf.is_dict(v) or isinstance(v, dict)):
        raise ConfigError(key, f"got {v!r}; it must be {what}" + (", or null" if optional else ""))


def check_bool(cfg, key: str) -> None:
    v = _value(cfg, key)
    if not isinstance(v, bool):
        raise ConfigError(key, f"got {v!r}; it must be true or false")


def check_choice(cfg, key: str, choices, *, optional: bool = False) -> None:
    v = _value(cfg, key)
    if v is None and optional:
        return
    if v not in choices:
        raise ConfigError(key, f"got {v!r}; choose one of {', '.join(map(str, choices))}")


def check_matching(matching) -> None:
    """The checks of :func:`validate_config` on one ``matching`` node alone (the evaluate stage's
    own guard): a :class:`~pipeline.errors.ConfigError` naming the ``matching.*`` key."""
    try:
        values = OmegaConf.to_container(matching, resolve=True) if OmegaConf.is_config(matching) else dict(matching)
    except Exception as exc:  # an interpolation that does not resolve
        raise ConfigError("matching", f"cannot be resolved: {exc}") from None
    _check_matching(OmegaConf.create({"matching": values}))


def _check_matching(cfg) -> None:
    from evaluation.matching import READINGS, RULES

    check_int(cfg, "matching.min_reference_length", minimum=1, maximum=MAX_FRAMES, what="frames")
    check_int(cfg, "matching.tolerance", minimum=0, maximum=MAX_FRAMES, what="frames")
    check_int(cfg, "matching.boundary_margin", minimum=0, maximum=MAX_FRAMES, optional=True, what="frames")
    check_choice(cfg, "matching.rule", RULES)
    check_choice(cfg, "matching.reading", READINGS)
    _check_list_of(cfg, "matching.curve_rules", RULES, optional=True)
    _check_list_of(cfg, "matching.curve_readings", READINGS, optional=True)
    check_int(cfg, "matching.chance.draws", minimum=0, maximum=MAX_CHANCE_DRAWS,
              what="random draws of the chance control; 0: the uniform control only")
    check_number(cfg, "matching.chance.level", low=0, high=1, open_low=True, open_high=True,
                 what="the level of the random control's central interval, e.g. 0.95")
    check_number(cfg, "matching.chance.max_standard_error", low=0, high=1, open_low=True, open_high=True,
                 optional=True, what="a fraction, 0.005 = 0.5 points; null: exactly matching.chance.draws draws")
    check_int(cfg, "matching.chance.seed", minimum=0, maximum=MAX_SEED, optional=True,
              what="the seed of the random draws, as numpy takes it")
    taus = _value(cfg, "matching.tolerances")
    if not (OmegaConf.is_list(taus) or isinstance(taus, (list, tuple))) or len(taus) == 0:
        raise ConfigError("matching.tolerances", f"got {taus!r}; it must be a non-empty list of integers in "
                          f"[0, {MAX_FRAMES}]")
    for i in range(len(taus)):
        check_int(cfg, f"matching.tolerances[{i}]", minimum=0, maximum=MAX_FRAMES, what="frames")


def _check_top_level(cfg) -> None:
    from pipeline.stages import STAGES

    check_choice(cfg, "stage", STAGES)
    check_int(cfg, "seed", minimum=0, maximum=MAX_SEED, what="as numpy's RandomState takes it")
    check_bool(cfg, "progress")
    check_bool(cfg, "strict")
    check_number(cfg, "segment_timeout_s", low=0, high=MAX_SECONDS, open_low=True, optional=True,
                 what="seconds of one episode's segmentation, at most a week; null means no limit")
    _module_names(cfg)
    check_text(cfg, "cache_dir", what="the path of a folder for tumbench's caches", path=True)
    # A cache folder that exists read-only is used as it is: its entries are read, and an entry
    # that cannot be written is a warning naming the path, never a lost result.
    _check_folder_can_be_made("cache_dir", Path(_value(cfg, "cache_dir")).expanduser().resolve(), writable=False)
    from pipeline.run_folder import check_cache_dir

    check_cache_dir(_value(cfg, "cache_dir"))


def _check_experiment(cfg) -> None:
    name = _value(cfg, "experiment.name")
    if not isinstance(name, str) or not SAFE_NAME.match(name):
        raise ConfigError("experiment.name", f"got {name!r}; it names folders, so use letters, digits and "
                          "_ . + - only, not starting with a dot")
    check_text(cfg, "experiment.description", optional=True, what="a sentence saying what the experiment measures")
    _check_mapping(cfg, "experiment.episodes", what="a mapping of dataset manifest names to lists of episode "
                   "names (null: every episode), e.g. {tum_kitchen: [0-0]}")
    for manifest in _value(cfg, "experiment.episodes") or {}:
        names = _value(cfg, f"experiment.episodes.{manifest}")
        if names is not None and not (OmegaConf.is_list(names) or isinstance(names, (list, tuple))):
            raise ConfigError(f"experiment.episodes.{manifest}", f"got {names!r}; it must be a list of episode "
                              "names, or null (every episode)")
    _check_mapping(cfg, "experiment.variants", what="a mapping of variant names to {dotted.key: value} settings")
    variant = _value(cfg, "experiment.variant")
    variants = _value(cfg, "experiment.variants") or {}
    if variant and variant not in variants:
        raise ConfigError("experiment.variant", f"got {variant!r}; choose one of {', '.join(variants) or '(none defined)'}")
    if _value(cfg, "experiment.aggregate") is not None:  # a sweep experiment: its kind must exist
        _value(cfg, "experiment.aggregate.kind")
        from pipeline.stages.aggregate import aggregate_kind

        aggregate_kind(cfg)
    if _value(cfg, "experiment.tuning") is not None:
        _check_tuning(cfg)
    if _value(cfg, "experiment.tssb") is not None:  # the TSSB report's methods and margin
        from pipeline.stages.tssb_report import methods_from_config

        methods_from_config(cfg)
        margin = _value(cfg, "experiment.tssb.margin")
        if margin is not None and (isinstance(margin, bool) or not isinstance(margin, (int, float))
                                   or not 0 <= margin < 1):
            raise ConfigError("experiment.tssb.margin", f"got {margin!r}; a covering difference in [0, 1), e.g. 0.02")


def _check_tuning(cfg) -> None:
    """``experiment.tuning`` (:mod:`pipeline.search_space`, :mod:`evaluation.tuning`): the bound on
    the settings and its seed, the metrics a setting is chosen on (each with a direction), alpha."""
    from evaluation.tuning import higher_is_better

    check_int(cfg, "experiment.tuning.max_settings", minimum=1, maximum=MAX_SETTINGS, optional=True,
              what="settings per segmenter, the defaults included; null: the whole grid")
    check_int(cfg, "experiment.tuning.seed", minimum=0, maximum=MAX_SEED, what="the seed of the random subset")
    check_number(cfg, "experiment.tuning.alpha", low=0, high=1, open_low=True, open_high=True,
                 what="the level of the Friedman test and the critical difference, e.g. 0.05")
    metrics = _value(cfg, "experiment.tuning.metrics")
    if not (OmegaConf.is_list(metrics) or isinstance(metrics, (list, tuple))) or not metrics:
        raise ConfigError("experiment.tuning.metrics", f"got {metrics!r}; it must be a non-empty list of metrics, "
                          "e.g. [similarity, covering]")
    for i, name in enumerate(metrics):
        try:
            higher_is_better(name)
        except ValueError as exc:
            raise ConfigError(f"experiment.tuning.metrics[{i}]", f"{exc}; choose metrics with a direction, e.g. "
                              "similarity, boundary_f1, covering, f1_tcpdbench, hausdorff") from None


def _check_report(cfg) -> None:
    from pipeline.run_folder import check_report_dir

    check_bool(cfg, "report.figures")
    check_int(cfg, "report.dpi", minimum=DPI_RANGE[0], maximum=DPI_RANGE[1], what="dots per inch of the figures")
    check_text(cfg, "report.study_results", what="the path of a reproduction study's study.csv", path=True)
    _check_study_results(cfg)
    check_text(cfg, "report.tuning_results", what="the path of a tuning sweep's sweep_results.csv", path=True)
    _check_tuning_results(cfg)
    check_text(cfg, "report.dir", what="the path of a folder for the run's report (default: the run's own folder)", path=True)
    out = Path(str(_value(cfg, "report.dir"))).expanduser().resolve()
    committed = (PROJECT_ROOT / "reports").resolve()
    if out == committed or committed in out.parents:
        raise ConfigError("report.dir", f"{out} is inside the committed reports/ ({committed}). Runs write to "
                          "their own folder; copy a finished run there with `tumbench-publish <run folder>`")
    _check_folder_can_be_made("report.dir", out)
    check_report_dir(out)


def _check_regular_file(key: str, value, what: str) -> None:
    """``value`` is the path of a regular file (not a folder, a FIFO or a device: each is named as
    what it is, before anything opens it)."""
    import stat

    from pipeline.run_folder import check_not_home_shorthand

    if not isinstance(value, str) or not value.strip():
        raise ConfigError(key, f"got {value!r}; it must be {what}")
    check_not_home_shorthand(key, value)
    path = Path(value).expanduser()
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(key, f"{path}: no such file; fix the path, or remove the entry") from None
    except OSError as exc:
        raise ConfigError(key, f"{path} cannot be read ({exc.strerror}); fix the path, or remove the entry") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else \
            "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
        raise ConfigError(key, f"{path} is not a regular file but {kind}; give {what}")


def _check_tuning_results(cfg) -> None:
    """``report.tuning_results`` is a tuning sweep's table (read as the report reads it, with its
    bound), or absent (the report then says there is none): found before any work, not after it."""
    from pipeline.stages.upper_bound import read_tuning_results

    try:
        read_tuning_results(Path(str(_value(cfg, "report.tuning_results"))).expanduser())
    except DataFormatError as exc:
        raise ConfigError("report.tuning_results", str(exc)) from None


def _check_study_results(cfg) -> None:
    """``report.study_results`` is a reproduction study's table (read as the report reads it, with
    its bound), or absent at its default place (the report then says there is none): a path the
    user gave must name one."""
    from pipeline.stages.study import read_study

    path = Path(str(_value(cfg, "report.study_results"))).expanduser()
    try:
        read_study(path)
    except FileNotFoundError:
        if path.resolve() != _default_study_results():
            raise ConfigError("report.study_results", f"{path}: no such file; give the study.csv of a "
                              "`tumbench experiment=reproduction_study` sweep, or leave the key at its default") from None
    except DataFormatError as exc:
        raise ConfigError("report.study_results", str(exc)) from None


def _default_study_results() -> Path | None:
    """Where ``report.study_results`` points by default (conf/report/default.yaml, resolved for
    this run's working directory), or None when that cannot be resolved here."""
    try:
        node = OmegaConf.load(PROJECT_ROOT / "conf" / "report" / "default.yaml")
        return Path(str(OmegaConf.select(node, "study_results", throw_on_resolution_failure=True))).resolve()
    except Exception:  # no Hydra runtime (a config built by hand): no default to compare with
        return None


def _check_download_dir(key: str, folder: Path) -> None:
    """A download folder the user names is outside the checkout or below its ignored
    ``datasets/cache/`` or ``.cache/``, and is new, empty or one tumbench made (it holds
    :data:`pipeline.fetch.DOWNLOAD_MARKER`): the fetcher replaces a file of a manifest's name
    whose checksum differs, so it must never work in a folder of the user's own files."""
    from pipeline.fetch import DOWNLOAD_MARKER
    from pipeline.run_folder import CACHE_ROOT, check_cache_dir

    check_cache_dir(folder, key, allowed=((CACHE_ROOT,), ("datasets", "cache")))
    try:
        entries = [p.name for p in folder.iterdir()] if folder.is_dir() else []
    except OSError:
        return  # unreadable: the fetch names the folder and the cause
    if entries and DOWNLOAD_MARKER not in entries:
        raise ConfigError(key, f"{folder} holds files ({', '.join(sorted(entries)[:3])}"
                          f"{', ...' if len(entries) > 3 else ''}) and is not a tumbench download folder (it has "
                          f"no {DOWNLOAD_MARKER}): downloads replace files of a manifest's name there. Give a new or "
                          "empty folder, or leave it at its default")


def _check_folder_can_be_made(key: str, folder: Path, *, writable: bool = True) -> None:
    """``folder`` is a folder, or can be made: the nearest existing path above it is a folder
    that this user may write in, on a file system mounted read-write. (What this cannot see, a
    file system that refuses what its mode allows, is reported by the run's first write, also as
    a bad ``key``.) With ``writable=False`` only the first part is checked: a folder that exists
    and cannot be written is allowed (a read-only cache is read, and a failed write is a warning)."""
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        kind = "a file" if probe.is_file() else "not a folder (a device, a FIFO or a socket)"
        raise ConfigError(key, f"{folder} cannot be a folder: {probe} is {kind}. Give a folder for the run's files")
    if not writable and probe == folder:
        return
    fs = os.statvfs(probe) if hasattr(os, "statvfs") else None  # not on Windows
    read_only = fs is not None and bool(fs.f_flag & os.ST_RDONLY)
    pseudo = fs is not None and fs.f_blocks == 0  # /proc, /sys: no blocks to store a file in
    if read_only or pseudo or not os.access(probe, os.W_OK | os.X_OK):
        why = ("is on a read-only file system" if read_only else "is on a pseudo file system (such as /proc) that "
               "stores no files" if pseudo else "is not writable by this user")
        raise ConfigError(key, f"{folder} cannot be written: {probe} {why}. Give a folder the run can write")


def _check_tracking(cfg) -> None:
    if _value(cfg, "tracking") is None:
        return
    check_bool(cfg, "tracking.enabled")
    off = not _value(cfg, "tracking.enabled")  # then both may be null
    check_text(cfg, "tracking.uri", optional=off, what="sqlite:///<path> or http(s)://host:port (or tracking=none)")
    check_text(cfg, "tracking.experiment_name", optional=off, what="the MLflow experiment's name, e.g. tumbench/fig13")
    if off:
        return
    from pipeline.mlflow_client import check_tracking_uri, sqlite_path

    uri = str(_value(cfg, "tracking.uri"))
    db = sqlite_path(uri)
    if db is not None:
        _check_folder_can_be_made("tracking.uri", db.resolve().parent)
    try:
        check_tracking_uri(uri)
    except ValueError as exc:
        raise ConfigError("tracking.uri", str(exc)) from None


def _check_dataset(cfg):
    """Check the dataset's values and build it (manifest, episode names). Returns the Dataset."""
    from evaluation.segments import STREAM_CHOICES
    from pipeline.run_folder import check_not_home_shorthand
    from pipeline.stages.data import build_dataset

    episodes = _value(cfg, "dataset.episodes")
    if episodes is not None:
        if not (OmegaConf.is_list(episodes) or isinstance(episodes, (list, tuple))):
            raise ConfigError("dataset.episodes", f"got {episodes!r}; it must be a list of episode names, or null (all)")
        names = [str(e) for e in episodes]
        if not names:
            raise ConfigError("dataset.episodes", "is empty: it selects no episode. List the episodes to run, "
                              "or set dataset.episodes=null for all of them")
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ConfigError("dataset.episodes", f"lists {', '.join(dupes)} more than once; name each episode once")
    mirror = _value(cfg, "dataset.mirror")
    if mirror not in (None, ""):
        check_not_home_shorthand("dataset.mirror", mirror)
        path = Path(str(mirror)).expanduser()
        if not path.is_dir():
            raise ConfigError("dataset.mirror", f"{path} is not a directory. Point it (or TUMBENCH_DATA_MIRROR) at "
                              "the folder holding the data, or set dataset.mirror=null to download")
    from pipeline import renamed

    for key in ("dataset.download_dir", "dataset.cache_dir"):  # the second: its old name (pipeline.renamed)
        if _value(cfg, key) is not None and not isinstance(_value(cfg, key), str):
            raise ConfigError(key, "it must be a path, or null")
        if isinstance(_value(cfg, key), str) and _value(cfg, key) != renamed.RENAMED:
            check_not_home_shorthand(key, _value(cfg, key))
            _check_folder_can_be_made(key, Path(_value(cfg, key)).expanduser().resolve())
            _check_download_dir(key, Path(_value(cfg, key)).expanduser())
    check_bool(cfg, "dataset.progress")
    check_text(cfg, "dataset._target_", what="a class as module.Class (pipeline.datasets.load_dataset: the manifest's)")
    check_text(cfg, "dataset.manifest", what="a manifest's name (datasets/<name>.yaml) or path", path=True)
    # The options of one dataset class (TUM Kitchen's): checked where the config has them.
    if "representation" in cfg.dataset:
        from pipeline.datasets.tum_kitchen import TumKitchen

        check_choice(cfg, "dataset.representation", TumKitchen.REPRESENTATIONS)
    if "cross_check" in cfg.dataset:
        check_bool(cfg, "dataset.cross_check")
    if "skeleton" in cfg.dataset:
        check_text(cfg, "dataset.skeleton", optional=True, what="a BVH file of the manifest, or a path", path=True)
    if "local_files" in cfg.dataset:
        _check_mapping(cfg, "dataset.local_files", what="a mapping of manifest file names to paths of your copies")
        for name, local in (_value(cfg, "dataset.local_files") or {}).items():
            _check_regular_file(f"dataset.local_files.{name}", local, "the path of your copy of the manifest's file")
    if "download_deadline_s" in cfg.dataset:
        from pipeline.datasets.base import check_download_deadline

        try:
            check_download_deadline(_value(cfg, "dataset.download_deadline_s"))
        except ValueError as exc:
            raise ConfigError("dataset.download_deadline_s", str(exc).removeprefix("dataset.download_deadline_s ")) from None
        check_number(cfg, "dataset.download_deadline_s", low=0, high=MAX_SECONDS, open_low=True, optional=True,
                     what="seconds of one download, at most a week; null means no limit")
    if OmegaConf.select(cfg, "dataset.stride") is not None:
        check_int(cfg, "dataset.stride", minimum=1, maximum=MAX_STRIDE, what="keep every n-th frame")
    if OmegaConf.select(cfg, "dataset.max_length_mismatch") is not None:
        check_int(cfg, "dataset.max_length_mismatch", minimum=0, maximum=MAX_FRAMES, what="frames")
    streams = _value(cfg, "dataset.reference_streams")
    if not isinstance(streams, str) or not streams.strip():
        raise ConfigError("dataset.reference_streams", f"got {streams!r}; name a stream choice or label columns")
    try:
        with warnings.catch_warnings(record=True) as caught:  # a renamed key: a tumbench warning, once
            warnings.simplefilter("always", FutureWarning)
            dataset = build_dataset(cfg.dataset)
        for w in caught:
            if issubclass(w.category, FutureWarning):
                log.warning("%s", w.message)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    except ConfigError:
        raise
    except Exception as error:
        exc = error  # Hydra wraps the class's own error: name that one
        while getattr(exc, "__cause__", None) is not None:
            exc = exc.__cause__
        if isinstance(exc, ConfigError):
            raise exc from None
        text = f"{type(exc).__name__}: {exc}"
        key = ("dataset.episodes" if "episode" in str(exc) and "is not in" in str(exc)
               else "dataset.stride" if "stride" in str(exc) else "dataset.manifest"
               if isinstance(exc, (OSError, KeyError, DataFormatError)) or "manifest" in str(exc).lower() else "dataset")
        raise ConfigError(key, f"the dataset cannot be built: {text}") from None
    # One place names a dataset's class: its manifest's parser. A conf/dataset file of the older
    # kind, whose _target_ is a class, must build that class, or the two disagree silently.
    from pipeline.datasets import dataset_class

    if type(dataset) is not dataset_class(dataset.manifest.parser, dataset.manifest):
        built = f"{type(dataset).__module__}.{type(dataset).__qualname__}"
        raise ConfigError("dataset._target_", f"builds {built}, but the manifest {dataset.manifest.path} names "
                          f"parser: {dataset.manifest.parser}; set dataset._target_ to pipeline.datasets.load_dataset "
                          "(the manifest decides), or name that class in the manifest")
    known = dataset.manifest.meta.get("label_streams")
    cols = STREAM_CHOICES.get(streams) or tuple(s.strip() for s in streams.split(",") if s.strip())
    if known:
        unknown = [c for c in cols if c not in known]
        if unknown:
            choices = [k for k, v in STREAM_CHOICES.items() if set(v) <= set(known)] + list(known)
            raise ConfigError("dataset.reference_streams", f"got {streams!r}: {', '.join(unknown)} is not a label "
                              f"stream of {dataset.name}; choose one of {', '.join(dict.fromkeys(choices))}")
    return dataset


def _check_segmenter(cfg, dataset=None):
    """Build the segmenter: its class must import and take every configured parameter."""
    from hydra.utils import instantiate

    target = _value(cfg, "segmenter._target_")
    if not isinstance(target, str) or "." not in target:
        raise ConfigError("segmenter._target_", f"got {target!r}; it must name a class as module.Class")
    try:
        seg_cfg = OmegaConf.to_container(cfg.segmenter, resolve=True)
    except Exception as exc:
        raise ConfigError("segmenter", f"cannot be resolved: {exc}") from None
    # Episode metadata (episode:<key>, pipeline.episode): the dataset must declare the key; the
    # value comes per episode, so the parameter is left to its default for the checks here.
    from pipeline.episode import METADATA_PREFIX, metadata_references

    search = seg_cfg.pop("search", None)  # the harness's search space, not a parameter (pipeline.search_space)
    declared = dict((dataset.manifest.meta.get("episode_metadata") or {}) if dataset is not None else {})
    for name, key in metadata_references(seg_cfg).items():
        if key not in declared:
            raise ConfigError(f"segmenter.{name}", f"{METADATA_PREFIX}{key} names episode metadata that dataset "
                              f"{dataset.name if dataset is not None else '?'} does not provide (it provides: "
                              f"{', '.join(declared) or 'none'}); name one of those, or give a value")
        del seg_cfg[name]
    try:
        segmenter = instantiate(seg_cfg, _convert_="all")
    except Exception as exc:
        cause = exc
        while getattr(cause, "__cause__", None) is not None:
            cause = cause.__cause__
        if isinstance(cause, (ImportError, AttributeError)) or "Error locating target" in str(exc):
            raise ConfigError("segmenter._target_", f"{target!r} cannot be imported: {cause}. Is its module on "
                              "PYTHONPATH (or installed)?") from None
        raise ConfigError("segmenter", f"{target} cannot be built from its parameters: "
                          f"{type(cause).__name__}: {cause}") from None
    # Values that cannot work whatever the data, and a parameter given under its old name (which
    # works, and says so): both before any work.
    try:
        if callable(getattr(segmenter, "check_params", None)):
            segmenter.check_params()
        messages = segmenter.renamed_param_messages() if hasattr(segmenter, "renamed_param_messages") else []
    except ConfigError:  # a renamed parameter given under both names: keyed by its old name
        raise
    except (ValueError, TypeError) as exc:
        name = target.rpartition(".")[2]
        text = str(exc).removeprefix(f"{name}: ")
        # The key is the parameter the message starts with (check_params names it first).
        first = re.match(r"[A-Za-z_][A-Za-z0-9_]*", text)
        params = segmenter.get_params(deep=False) if callable(getattr(segmenter, "get_params", None)) else {}
        key = f"segmenter.{first.group()}" if first and first.group() in params else "segmenter"
        raise ConfigError(key, f"{name}: {text}") from None
    for name in getattr(segmenter, "folder_params", ()):  # folders the segmenter keeps its fits in
        folder = getattr(segmenter, name)
        if folder not in (None, ""):
            _check_folder_can_be_made(f"segmenter.{name}", Path(str(folder)).expanduser().resolve())
            from pipeline.run_folder import check_cache_dir

            check_cache_dir(folder, f"segmenter.{name}")
    for message in messages:
        log.warning("%s", message)
    if search is not None:
        _check_search_space(cfg, segmenter)
    return segmenter


def _check_search_space(cfg, segmenter) -> None:
    """``segmenter.search`` (:mod:`pipeline.search_space`): a ``source`` text and a ``grid`` of
    parameters of the segmenter's class, each a non-empty list or a range spec whose every value
    the segmenter's own ``check_params`` accepts."""
    import copy

    from pipeline.renamed import RENAMED
    from pipeline.search_space import SPACE_KEYS, expand_values

    _check_mapping(cfg, "segmenter.search", what="a mapping with source (a text) and grid (parameter -> values)")
    for key in _value(cfg, "segmenter.search"):
        if key not in SPACE_KEYS:
            raise ConfigError(f"segmenter.search.{key}", f"is not a key of a search space; its keys are "
                              f"{', '.join(SPACE_KEYS)}")
    check_text(cfg, "segmenter.search.source", what="where the space comes from (a paper, a benchmark's grid)")
    _check_mapping(cfg, "segmenter.search.grid", optional=False, what="a mapping of parameter -> values")
    params = segmenter.get_params(deep=False)
    name = type(segmenter).__name__
    for param in _value(cfg, "segmenter.search.grid"):
        key = f"segmenter.search.grid.{param}"
        if param not in params:
            raise ConfigError(key, f"{param!r} is not a parameter of {name}; its parameters are {', '.join(params)}")
        spec = _value(cfg, key)
        if OmegaConf.is_dict(spec):  # a range spec: its one key is read (and so checked) here
            spec = {name: _value(cfg, f"{key}.{name}") for name in spec}
        try:
            values = expand_values(key, spec)
        except ValueError as exc:  # the message starts with the key at fault
            at, _, text = str(exc).partition(": ")
            raise ConfigError(at, text) from None
        # A tuning run sets the parameter by its new name, so an old name of it is not given.
        unset_old = {old: RENAMED for old, new in getattr(segmenter, "renamed_params", {}).items()
                     if new == param and old in params}
        for i, v in enumerate(values):
            trial = copy.copy(segmenter).set_params(**{param: v}, **unset_old)
            try:
                trial.check_params()
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"{key}[{i}]", f"{v!r} is refused by {name}: "
                                  f"{str(exc).removeprefix(f'{name}: ')}") from None


def appended_key_errors(cfg, overrides: list[str], groups) -> list[tuple[str, str]]:
    """``(key, message)`` for each ``+key=value`` override that adds a key nothing reads: a
    misspelt key appended as Hydra's own message suggests (``+matching.tolerence=3``) would run
    at the default, so it is a bad setting. A segmenter's parameters, Hydra's keys and an
    experiment's episodes and variants are read elsewhere, and pass."""
    known = [k for k in _flat_keys(OmegaConf.to_container(cfg, resolve=False))]
    out = []
    for ov in overrides:
        if not ov.startswith("+") or ov.startswith("++"):
            continue
        key = ov.lstrip("+").split("=", 1)[0].strip()
        if "." not in key and key in groups:  # +group=option: a config group appended
            continue
        if key.startswith(_OPEN_PREFIXES):
            continue
        near = difflib.get_close_matches(key, [k for k in known if k != key], n=1, cutoff=0.6)
        hint = f" (did you mean {near[0]}?)" if near else ""
        out.append((key, f"`{ov}` adds the key {key}, which nothing in tumbench reads{hint}: it would have no "
                    "effect. Give a key the config has (`tumbench --cfg job` lists them), without the +"))
    return out


def _flat_keys(d, prefix: str = ""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _flat_keys(v, f"{prefix}{k}.")
    else:
        yield prefix.rstrip(".")


def import_user_modules(cfg) -> list[str]:
    """Import every module of the top-level ``imports`` (what a user's metric or aggregate kind
    registers happens then); a module that cannot be imported is a :class:`ConfigError` naming
    the key. Returns the names imported."""
    import importlib

    names = _module_names(cfg)
    for name in names:
        try:
            importlib.import_module(name)
        except Exception as exc:  # ImportError, or the module's own error while registering
            raise ConfigError("imports", f"{name!r} cannot be imported: {type(exc).__name__}: {exc} "
                              "(is its folder on PYTHONPATH?)") from None
    return list(names)


def _module_names(cfg) -> list[str]:
    """The module names of the top-level ``imports`` (none when it is absent or null)."""
    names = _value(cfg, "imports") if "imports" in cfg else None
    if names is None:
        return []
    if isinstance(names, str) or not (OmegaConf.is_list(names) or isinstance(names, (list, tuple))) \
            or not all(isinstance(n, str) and n for n in names):
        raise ConfigError("imports", f"got {names!r}; it must be a list of module names, e.g. [mymetrics.longest_segment]")
    return list(names)


def apply_renamed_keys(cfg: DictConfig) -> DictConfig:
    """Move a value given under a renamed key's old name to its new name (the old one back to
    ``renamed``), after :func:`validate_config` has warned about it and refused both at once:
    records, the stage cache key, ``config.yaml`` and MLflow then name the key that was used,
    and a run written with the old name reuses the fits of one written with the new."""
    from hydra.utils import get_class

    from pipeline import renamed

    moves = [("dataset", old, new, former) for old, new, former in renamed.DATASET_RENAMES]
    target = _value(cfg, "segmenter._target_")
    try:
        cls = get_class(target) if isinstance(target, str) else None
    except Exception:  # validation has named an unimportable class already
        cls = None
    moves += [("segmenter", old, new, renamed.RENAMED)
              for old, new in (getattr(cls, "renamed_params", None) or {}).items()]
    with open_dict(cfg):
        for group, old, new, former in moves:
            node = cfg.get(group)
            if node is not None and old in node:
                if renamed.was_given(node[old], former):
                    node[new] = node[old]
                node[old] = renamed.RENAMED
    return cfg


def validate_config(cfg: DictConfig, *, overrides: list[str] | None = None, groups=()) -> DictConfig:
    """Check every value a run will use; raise :class:`~pipeline.errors.ConfigError` on the first
    bad one, and an appended key nothing reads (:func:`appended_key_errors`). Returns ``cfg``."""
    _check_top_level(cfg)
    _check_experiment(cfg)
    _check_report(cfg)
    _check_tracking(cfg)
    _check_matching(cfg)
    dataset = _check_dataset(cfg)
    if _value(cfg, "stage") != "data":
        _check_segmenter(cfg, dataset)
    for key, message in appended_key_errors(cfg, overrides or [], groups):
        raise ConfigError(key, message)
    return cfg


def checked_keys(cfg: DictConfig) -> set[str]:
    """The dotted keys one :func:`validate_config` pass over ``cfg`` reads (and so checks), with
    ``segmenter.<p>`` for every parameter the segmenter's class takes (its ``check_params``
    checks them; the tests hold each to it). Raises as :func:`validate_config` does."""
    read: set[str] = set()
    token = _READ.set(read)
    try:
        validate_config(cfg)
    finally:
        _READ.reset(token)
    if _value(cfg, "stage") != "data":
        import inspect

        from hydra.utils import get_class

        params = inspect.signature(get_class(_value(cfg, "segmenter._target_"))).parameters
        read |= {f"segmenter.{p}" for p in params if p not in ("self", "args", "kwargs")}
    return read
