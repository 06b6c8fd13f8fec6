"""Run the stages data -> segment -> evaluate -> report over the selected episodes.

One invocation (or one job of a sweep) gives one result record per (episode, configuration), in
the spirit of TCPDBench's records: every record carries the parameters, the data checksum, a
status (``success``, ``labels_only``, ``failed``, ``timeout``, ``data_error``), the error if any,
and the runtime.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from evaluation.segments import Segments, reference_segments
from pipeline.cache import StageCache
from pipeline.hydra_context import config_choices, task_overrides
from pipeline.records import fit_time
from pipeline.run_folder import (PROCESS_EXIT, exit_code, git_commit, open_run_folder, run_identity, status_counts,
                                 unfinished_ending, utc_now, write_status)
from pipeline.search_space import tuning_settings, with_setting, without_search
from pipeline.stages import STAGES
from pipeline.stages.data import build_dataset
from pipeline.stages.evaluate import check_matching_config, evaluate_segmentation, reference_columns
from pipeline.stages.segment import SegmentationRecord, run_segment_stage

log = logging.getLogger("tumbench")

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
    experiment_id: str | None = None
    wall_time_s: float = 0.0
    #: The process's exit code for this run (see pipeline.app).
    exit_code: int = 0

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


def run_episode(dataset, name: str, cfg: DictConfig, cache: StageCache, until: str) -> EpisodeOutcome:
    """Data, segment and (unless ``until='segment'``) evaluate one episode. Never raises: the
    record says what happened (``data_error`` or ``failed``, with the error) and the run goes
    on, so one bad episode or setting cannot cost a sweep its other results. The record carries
    the wall-clock start and end of the episode's work (``started_at``, ``finished_at``, seconds
    since the epoch), so a tracking run logged afterwards spans the work itself."""
    started = time.time()
    outcome = _run_episode_safely(dataset, name, cfg, cache, until)
    outcome.record.update(started_at=started, finished_at=time.time())
    return outcome


def _run_episode_safely(dataset, name: str, cfg: DictConfig, cache: StageCache, until: str) -> EpisodeOutcome:
    try:
        return _run_episode(dataset, name, cfg, cache, until)
    except Exception as exc:
        import traceback

        log.error("episode %s/%s failed outside the segmenter: %s", dataset.name, name, exc)
        return EpisodeOutcome({"dataset": dataset.name, "episode": name, "segmenter": _segmenter_label(cfg.segmenter),
                               "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                               "traceback": traceback.format_exc(limit=8), "variant": cfg.experiment.get("variant"),
                               "overrides": list(task_overrides())})


def _run_episode(dataset, name: str, cfg: DictConfig, cache: StageCache, until: str) -> EpisodeOutcome:
    seg_cfg = cfg.segmenter
    base = {
        "dataset": dataset.name, "episode": name,
        "segmenter": _segmenter_label(seg_cfg),
        "segmenter_params": OmegaConf.to_container(without_search(seg_cfg), resolve=True),
        "matching": OmegaConf.to_container(cfg.matching, resolve=True),
        "overrides": list(task_overrides()),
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
                  cache_key=seg.key, oracle=seg.oracle, **seg.summary)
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
    return config_choices().get("segmenter") or str(seg_cfg.get("_target_", "")).rpartition(".")[2]


def run_stages(cfg: DictConfig, until: str = "all") -> RunResult:
    """Run the stages over every selected episode; see the module docstring.

    Everything goes to the run's own folder, ``report.dir`` (Hydra's run directory by default),
    with ``run.json`` saying what ran and whether it finished (:mod:`pipeline.run_folder`).
    """
    if until not in STAGES:
        raise ValueError(f"stage={until!r}: choose one of {', '.join(STAGES)}")
    if until == "data":  # fetches and parses only: not a run of the segmenter
        raise ValueError("stage='data' is pipeline.stages.data.run_data_stage (it segments nothing); "
                         f"run_stages runs one of {', '.join(s for s in STAGES if s != 'data')}")
    from pipeline.stages.tracking import RunTracking

    t0 = time.perf_counter()
    cfg = apply_variant(cfg)
    check_matching_config(cfg.matching)  # a bad matching value must fail before any fit
    dataset = build_dataset(cfg.dataset)
    result = RunResult(report_dir=Path(os.path.abspath(Path(cfg.report.dir).expanduser())))
    strict = bool(cfg.get("strict", False))
    # The run's first write (a folder that cannot be written is a bad report.dir), then the cache.
    open_run_folder(result.report_dir, **run_identity(cfg, dataset.name), git_commit=git_commit(),
                    status="running", started_utc=utc_now())
    cache = StageCache(Path(cfg.cache_dir), "segment")

    tracking = RunTracking.open(cfg)
    result.tracking_uri, result.parent_run_id = tracking.uri, tracking.parent_id
    # A sweep's job names the sweep's parent run; the sweep's own summary gives the links.
    result.experiment_id = tracking.tracker.experiment_id if tracking.tracker and tracking.owns_parent else None
    ok = False
    try:
        from pipeline import progress

        names = dataset.episode_names()
        # One setting (the config's own) unless the experiment tunes (experiment.tuning): then
        # every setting of the segmenter's search space on every episode, each record saying which.
        settings = tuning_settings(cfg)
        tuning = cfg.experiment.get("tuning") is not None
        work = [(setting, name) for setting in settings for name in names]
        progress.configure(cfg.get("progress", True), nested=True)  # the fit's own bars go below this one
        bar = progress.episode_bar(len(work), f"{cfg.experiment.name}: episodes")
        for (order, sid, changes), name in work:
            bar.show(f"{dataset.name}/{name}" + (f" {sid}" if tuning else ""))
            outcome = run_episode(dataset, name, with_setting(cfg, changes) if changes else cfg, cache, until)
            rec = outcome.record
            if tuning:
                rec.update(setting_id=sid, setting_order=order, setting=changes)
            with progress.log_above_bars():  # a log line does not break the episode bar
                log.info("%s/%s%s: %s%s", dataset.name, name, f" [{sid}]" if tuning else "", rec["status"],
                         "" if rec.get("similarity") is None else
                         f", {rec['n_similar']}/{rec['n_reference']} similar ({100 * rec['similarity']:.2f}%),"
                         f" {rec.get('n_segments')} segments, {fit_time(rec)}")
            bar.done(rec)
            result.outcomes.append(outcome)
        bar.close()
        result.wall_time_s = time.perf_counter() - t0
        if until in ("report", "all"):
            from pipeline.stages.report import write_report

            write_report(result, cfg)
        tracking.log_outcomes(result, cfg)
        ok = True
    except KeyboardInterrupt:  # Ctrl-C: recorded as such (exit 130, as the shell reports it), then re-raised
        PROCESS_EXIT["interrupted"] = True
        raise
    finally:
        result.wall_time_s = time.perf_counter() - t0
        counts = status_counts(result.records)
        status, result.exit_code, tracked = (("complete", exit_code(counts, strict), "FINISHED") if ok
                                              else unfinished_ending())
        try:
            tracking.close(result, tracked)
        finally:
            write_status(result.report_dir, status=status, stage=until, finished_utc=utc_now(),
                         exit_code=result.exit_code, episodes=counts, wall_time_s=round(result.wall_time_s, 3))
    _print_summary(result, cfg)
    return result


def headline_lines(records: list[dict], cfg: DictConfig, limit: int = 8) -> list[str]:
    """One line per evaluated episode (at most ``limit``, then the mean): the headline similarity
    beside its random control and, for the TUM Kitchen episodes of Fig. 13, the paper's value."""
    from evaluation.tables import load_paper_fig13, paper_similarity_percent

    done = [r for r in records if r.get("similarity") is not None]
    if not done:
        return []
    paper = load_paper_fig13()
    head = (f"similarity at tau={cfg.matching.tolerance} frames ({cfg.matching.rule} matching, "
            f"reading {cfg.matching.get('reading', 'both_ends')}); chance = random splits, same count:")
    lines = [head]
    for r in done[:limit]:
        text = f"  {r['dataset']}/{r['episode']} {r['segmenter']}: {100 * r['similarity']:.2f}%"
        if r.get("random_similarity_mean") is not None:
            text += (f" vs chance {100 * r['random_similarity_mean']:.2f}% "
                     f"(lift {100 * r['similarity_lift']:+.2f} points, p={r['similarity_p_value']:.3f})")
        theirs = paper_similarity_percent(paper, r["dataset"], r["episode"])
        if theirs is not None:
            text += f"; paper: {theirs:.2f}%"  # what the paper reports, whatever segmenter ran here
        lines.append(text)
    if len(done) > limit:
        mean = sum(r["similarity"] for r in done) / len(done)
        lines.append(f"  ... {len(done) - limit} more; mean over {len(done)} episodes {100 * mean:.2f}%")
    return lines


def run_setting(cfg: DictConfig) -> str:
    """What tells this run from the other jobs of its sweep: its variant (``experiment.variant``)
    and, in a sweep, the job's overrides of the keys the sweep varies (``segmenter=hmm``); empty
    for a plain run without a variant."""
    from pipeline.hydra_context import in_multirun
    from pipeline.stages.tracking import swept_overrides

    variant = cfg.experiment.get("variant")
    shown = [f"variant {variant}"] if variant else []
    if in_multirun():
        shown += [o for o in swept_overrides(task_overrides()) if o.split("=", 1)[0].lstrip("+~") != "experiment.variant"]
    return ", ".join(shown)


def summary_head(result: RunResult, cfg: DictConfig, setting: str = "") -> str:
    """The first line of the summary a run prints: the experiment, its ``setting``
    (:func:`run_setting`) in brackets, the episodes by status and the wall time."""
    statuses = status_counts(result.records)
    return (f"tumbench {cfg.experiment.name}{f' [{setting}]' if setting else ''}: {len(result.records)} episode(s) "
            f"({', '.join(f'{v} {k}' for k, v in sorted(statuses.items()))}) in {result.wall_time_s:.1f} s")


def _print_summary(result: RunResult, cfg: DictConfig) -> None:
    print(f"\n{summary_head(result, cfg, run_setting(cfg))}")
    for line in headline_lines(result.records, cfg):
        print(f"  {line}")
    folder = result.report_dir
    if folder:
        from pipeline.atomic import folder_now

        now = folder_now(folder)
        if now is not None and now != Path(os.path.realpath(folder)):  # moved: the run wrote on where it went
            print(f"  run folder: {now} (named {folder}, which was moved there while the run went on; "
                  f"{folder} names another folder now)")
            folder = now
        else:
            print(f"  run folder: {folder}")
    if folder and (folder / "index.md").exists():
        print(f"  report:  {folder / 'index.md'}")
    if result.exit_code:
        why = "every episode failed" if not cfg.get("strict") or all(
            r["status"] in ("failed", "timeout", "data_error") for r in result.records) else \
            "strict=true and an episode failed"
        print(f"  exit code {result.exit_code}: {why}")
    if result.tracking_uri:
        from pipeline.stages.tracking import ui_links

        for line in ui_links(result.tracking_uri, result.experiment_id, result.parent_run_id):
            print(f"  {line}")
