"""Run the stages data -> segment -> evaluate -> report over the selected episodes.

One invocation (or one job of a sweep) gives one result record per (episode, configuration), in
the spirit of TCPDBench's records: every record carries the parameters, the data checksum, a
status (``success``, ``labels_only``, ``failed``, ``timeout``, ``data_error``), the error if any,
and the runtime.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from evaluation.segments import Segments, reference_segments
from pipeline.cache import StageCache, atomic_write_text
from pipeline.stages.data import build_dataset
from pipeline.stages.evaluate import check_matching_config, evaluate_segmentation, reference_columns
from pipeline.stages.segment import SegmentationRecord, run_segment_stage

log = logging.getLogger("tumbench")

STAGES = ("data", "segment", "evaluate", "report", "all")


@dataclass
class EpisodeOutcome:
    """Everything one episode produced: its record (JSON-able) and the objects figures need."""

    record: dict
    episode: object = None
    reference: object = None
    segmentation: SegmentationRecord | None = None
    predicted: Segments | None = None


@dataclass
class RunResult:
    outcomes: list[EpisodeOutcome] = field(default_factory=list)
    report_dir: Path | None = None
    tracking_uri: str | None = None
    parent_run_id: str | None = None
    wall_time_s: float = 0.0

    @property
    def records(self) -> list[dict]:
        return [o.record for o in self.outcomes]


def apply_variant(cfg: DictConfig) -> DictConfig:
    """Merge ``experiment.variants[experiment.variant]`` into the config (an ablation's setting).

    A variant is a mapping of dotted keys to values (``segmenter.ratio_range: [0.8, 1.0]``);
    sweeping ``experiment.variant`` runs one job per named setting, in any launcher.
    """
    exp = cfg.get("experiment", {})
    name = exp.get("variant")
    if not name:
        return cfg
    variants = exp.get("variants") or {}
    if name not in variants:
        raise KeyError(f"experiment.variant={name!r} is not one of experiment.variants: {', '.join(variants)}")
    with open_dict(cfg):
        for key, value in variants[name].items():
            OmegaConf.update(cfg, key, value, merge=False)
    return cfg


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        f = float(o)
        return f if np.isfinite(f) else None
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)


def dump_json(obj) -> str:
    def clean(x):
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(obj), default=_json_default, sort_keys=True)


def run_episode(dataset, name: str, cfg: DictConfig, cache: StageCache, until: str) -> EpisodeOutcome:
    """Data, segment and (unless ``until='segment'``) evaluate one episode. Never raises: the
    record says what happened (``data_error`` or ``failed``, with the error) and the run goes
    on, so one bad episode or setting cannot cost a sweep its other results."""
    try:
        return _run_episode(dataset, name, cfg, cache, until)
    except Exception as exc:
        import traceback

        log.error("episode %s/%s failed outside the segmenter: %s", dataset.name, name, exc)
        return EpisodeOutcome({"dataset": dataset.name, "episode": name, "segmenter": _segmenter_label(cfg.segmenter),
                               "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                               "traceback": traceback.format_exc(limit=8), "variant": cfg.experiment.get("variant"),
                               "overrides": list(_task_overrides())})


def _run_episode(dataset, name: str, cfg: DictConfig, cache: StageCache, until: str) -> EpisodeOutcome:
    seg_cfg = cfg.segmenter
    base = {
        "dataset": dataset.name, "episode": name,
        "segmenter": _segmenter_label(seg_cfg),
        "segmenter_params": OmegaConf.to_container(seg_cfg, resolve=True),
        "matching": OmegaConf.to_container(cfg.matching, resolve=True),
        "overrides": list(_task_overrides()),
        "variant": cfg.experiment.get("variant"),
    }
    try:
        episode = dataset.get(name)
    except Exception as exc:
        log.error("episode %s/%s: %s", dataset.name, name, exc)
        return EpisodeOutcome({**base, "status": "data_error", "error": f"{type(exc).__name__}: {exc}"})
    ref = reference_segments(episode.labels, dataset.reference_streams, int(cfg.matching.min_reference_length))
    record = {
        **base, **reference_columns(ref),
        "frames": episode.n_frames, "paper_frames": episode.provenance.get("paper_frames"),
        "data_checksum": episode.checksum, "provenance": episode.provenance,
    }
    if not episode.has_motion:
        record.update(status="labels_only", error=f"no motion: {episode.motion_unavailable}")
        return EpisodeOutcome(record, episode, ref)
    seg = run_segment_stage(episode, seg_cfg, cache, reference=ref.kept,
                            timeout_s=cfg.get("segment_timeout_s"))
    record.update(status=seg.status, error=seg.error, runtime_s=seg.runtime_s, cached=seg.cached,
                  cache_key=seg.key, **seg.summary)
    if seg.traceback:
        record["traceback"] = seg.traceback
    if seg.status != "success":
        return EpisodeOutcome(record, episode, ref, seg)
    predicted = Segments.from_boundaries(seg.boundaries, episode.n_frames)
    record["boundaries"] = seg.boundaries.tolist()
    if until != "segment":
        record.update(evaluate_segmentation(ref, predicted, cfg.matching))
    return EpisodeOutcome(record, episode, ref, seg, predicted)


def _segmenter_label(seg_cfg) -> str:
    """The segmenter's config name (conf/segmenter/<name>.yaml), else its class name."""
    try:
        from hydra.core.hydra_config import HydraConfig

        choice = HydraConfig.get().runtime.choices.get("segmenter")
        if choice:
            return str(choice)
    except Exception:
        pass
    return str(seg_cfg.get("_target_", "")).rpartition(".")[2]


def _task_overrides() -> list[str]:
    try:
        from hydra.core.hydra_config import HydraConfig

        return list(HydraConfig.get().overrides.task)
    except Exception:
        return []


def _in_multirun() -> bool:
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:
        return False


def _job_report_dir(cfg: DictConfig) -> Path:
    root = Path(cfg.report.dir)
    if not _in_multirun():
        if cfg.experiment.get("aggregate"):
            # One setting of an experiment made to be swept: beside the sweep's aggregate report,
            # never over it.
            return root / "single" / str(cfg.experiment.get("variant") or "default")
        return root
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    sweep = os.environ.get("TUMBENCH_SWEEP_ID") or Path(hc.runtime.output_dir).parent.name
    from pipeline.stages.aggregate import sweep_dirs

    return sweep_dirs(root, sweep, cfg.experiment)[1] / f"{hc.job.num:03d}"


def run_stages(cfg: DictConfig, until: str = "all") -> RunResult:
    """Run the stages over every selected episode; see the module docstring."""
    if until not in STAGES:
        raise ValueError(f"stage={until!r}: choose one of {', '.join(STAGES)}")
    t0 = time.perf_counter()
    cfg = apply_variant(cfg)
    check_matching_config(cfg.matching)  # a bad matching value must fail before any fit
    dataset = build_dataset(cfg.dataset)
    cache = StageCache(Path(cfg.cache_dir), "segment")
    result = RunResult(report_dir=_job_report_dir(cfg))

    from pipeline.stages.track import RunTracking

    tracking = RunTracking.open(cfg)
    result.tracking_uri, result.parent_run_id = tracking.uri, tracking.parent_id
    ok = False
    try:
        from tqdm.auto import tqdm

        names = dataset.episode_names()
        bar = tqdm(names, desc=f"{cfg.experiment.name}: episodes", unit="episode",
                   disable=not cfg.get("progress", True))
        for name in bar:
            bar.set_postfix_str(f"{dataset.name}/{name}")
            outcome = run_episode(dataset, name, cfg, cache, until)
            rec = outcome.record
            log.info("%s/%s: %s%s", dataset.name, name, rec["status"],
                     "" if rec.get("similarity") is None else
                     f", {rec['n_similar']}/{rec['n_reference']} similar ({100 * rec['similarity']:.2f}%),"
                     f" {rec.get('n_segments')} segments, {rec.get('runtime_s', 0):.1f} s"
                     f"{' (cached)' if rec.get('cached') else ''}")
            result.outcomes.append(outcome)
        result.wall_time_s = time.perf_counter() - t0
        if until in ("report", "all"):
            from pipeline.stages.report import write_report

            write_report(result, cfg)
        tracking.log_outcomes(result, cfg)
        ok = True
    finally:
        result.wall_time_s = time.perf_counter() - t0
        tracking.close(ok, result)
    _print_summary(result, cfg)
    return result


def write_records(path: Path, records: list[dict]) -> None:
    """One JSON record per line, written atomically."""
    atomic_write_text(path, "".join(dump_json(r) + "\n" for r in records))


def _print_summary(result: RunResult, cfg: DictConfig) -> None:
    statuses = {}
    for r in result.records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    print(f"\ntumbench {cfg.experiment.name}: {len(result.records)} episode(s) "
          f"({', '.join(f'{v} {k}' for k, v in sorted(statuses.items()))}) in {result.wall_time_s:.1f} s")
    if result.report_dir and (result.report_dir / "index.md").exists():
        print(f"  report:  {result.report_dir / 'index.md'}")
    if result.tracking_uri:
        print(f"  mlflow:  {result.tracking_uri}  (parent run {result.parent_run_id}); "
              f"browse with: mlflow ui --backend-store-uri {result.tracking_uri}")
