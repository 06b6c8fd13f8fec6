"""Data stage: fetch, verify and parse every selected episode; summarise what is there."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import pandas as pd
from hydra.utils import instantiate

from evaluation.segments import reference_segments
from pipeline.datasets.base import Dataset
from pipeline.episode import Episode

log = logging.getLogger(__name__)


def build_dataset(dataset_cfg) -> Dataset:
    """The Dataset a ``conf/dataset/*.yaml`` names (its ``_target_``).

    In a config, ``mirror: null`` means no mirror: the environment's default reaches the config
    through its own interpolation, so the class must not fall back to it again.
    """
    extra = {"mirror": False} if dataset_cfg.get("mirror") is None else {}
    return instantiate(dataset_cfg, _convert_="all", **extra)


def motion_source(provenance: dict) -> str:
    """Where an episode's motion came from: ``file[start:stop]``; without motion, the sources that
    could not be had, in parentheses."""
    src = provenance.get("motion_source") or provenance.get("rows", {}).get("motion")
    if not src:
        tried = provenance.get("motion_sources_tried")
        return f"({', '.join(tried)})" if tried else ""
    start, stop = src["rows"]
    return f"{src['file']}[{start}:{stop}]"


def skeleton_of(provenance: dict) -> str:
    """Whose bone offsets gave the positions: a file and its checksum, or why none was needed."""
    src = provenance.get("motion_source")
    if not src:
        return ""
    if src.get("skeleton"):
        return str(src["skeleton"])
    return "none (angles)" if provenance.get("representation") == "angles" else "none (positions in file)"


def describe_provenance(provenance: dict) -> str:
    """One line for reports: motion source and rows, representation, skeleton, cross-checks and any
    unverified input (with the file's actual sha256)."""
    parts = []
    if provenance.get("motion_source"):
        parts.append(f"motion from {motion_source(provenance)} ({provenance['motion_source'].get('format')}), "
                     f"{provenance.get('representation', 'positions')}, skeleton: {skeleton_of(provenance)}")
        parts += provenance["motion_source"].get("cross_check", [])
    for file_name, checksum in (provenance.get("unverified") or {}).items():
        parts.append(f"UNVERIFIED INPUT: {file_name} is a local copy with {checksum}, not the pinned file")
    return "; ".join(parts)


def table_columns(min_length: int) -> list[str]:
    """The data table's columns, in order (a row of an episode that failed has only some)."""
    return ["dataset", "episode", "frames", "paper_frames", "motion", "source", "skeleton", "reference_segments",
            f"short_(<{min_length})", "kept", "note"]


def summarise(episode: Episode, *, streams: str, min_length: int) -> dict:
    """One row of the data table: frames, motion or why not, where it came from, reference segments."""
    ref = reference_segments(episode.labels, streams, min_length)
    prov = episode.provenance
    motion = (f"{episode.motion.shape[0]} x {episode.motion.shape[1]}" if episode.has_motion
              else "labels only")
    cross = (prov.get("motion_source") or {}).get("cross_check", [])
    unverified = [f"UNVERIFIED INPUT: {f} ({c})" for f, c in (prov.get("unverified") or {}).items()]
    return {
        "dataset": episode.dataset,
        "episode": episode.name,
        "frames": episode.n_frames,
        "paper_frames": prov.get("paper_frames"),
        "motion": motion,
        "source": motion_source(prov),
        "skeleton": skeleton_of(prov).split(" (")[0],
        "reference_segments": len(ref.all),
        f"short_(<{min_length})": ref.n_short,
        "kept": len(ref.kept),
        "note": "; ".join(unverified + ([episode.motion_unavailable] if episode.motion_unavailable else [])
                          + prov.get("rules", []) + cross),
    }


@dataclass(frozen=True)
class DataStageResult:
    """What the data stage did: its table (one row per selected episode) and the exit code."""

    table: pd.DataFrame
    exit_code: int


def run_data_stage(cfg) -> DataStageResult:
    """Load every selected episode and print one line per episode. Returns the table and the
    exit code.

    The run's folder (``report.dir``) gets the table (``data.md`` as printed, ``data.csv``) and
    ``run.json``, as every run's folder does: ``stage`` "data", ``status`` "complete", or "failed"
    with exit code 1 when an episode's data is wrong. Such an episode gets a row saying so (the
    error is its note), also when every episode fails; after the table, one line says how many
    failed, and the exit code is 1. A stage stopped before its table (Ctrl-C, its own
    error) leaves run.json "interrupted" or "failed", never "running".
    """
    import os
    from pathlib import Path

    from pipeline.atomic import atomic_write_text
    from pipeline.run_folder import (PROCESS_EXIT, git_commit, open_run_folder, run_identity, unfinished_ending,
                                     utc_now, write_status)

    dataset = build_dataset(cfg.dataset)
    out = Path(os.path.abspath(Path(str(cfg.report.dir)).expanduser()))  # as named: a link is not followed
    open_run_folder(out, **run_identity(cfg, dataset.name), stage="data", git_commit=git_commit(), status="running",
                    started_utc=utc_now())
    rows, errors = [], []
    min_length = cfg.matching.min_reference_length
    finished = False
    try:
        for name in dataset.episode_names():
            try:
                episode = dataset.get(name)
            except Exception as exc:  # shown in the table, raised after it
                errors.append(exc)
                rows.append({"dataset": dataset.name, "episode": name, "motion": "ERROR",
                             "note": f"{type(exc).__name__}: {exc}"})
                continue
            rows.append(summarise(episode, streams=dataset.reference_streams, min_length=min_length))
        table = pd.DataFrame(rows, columns=table_columns(min_length))
        text = format_data_table(table, dataset.name, dataset.reference_streams, min_length)
        print(text)
        atomic_write_text(out / "data.md", text + "\n")
        atomic_write_text(out / "data.csv", table.to_csv(index=False))
        finished = True
    except KeyboardInterrupt:  # recorded as an interruption (exit 130), as a run's Ctrl-C is
        PROCESS_EXIT["interrupted"] = True
        raise
    finally:
        # Whatever stopped the stage (an error of its own, Ctrl-C), run.json says it did not finish.
        if not finished:
            status, code, _ = unfinished_ending()
        else:
            status, code = ("failed", 1) if errors else ("complete", 0)
        write_status(out, status=status, exit_code=code, finished_utc=utc_now(),
                     episodes={"data_error": len(errors), "loaded": len(rows) - len(errors)})
    if errors:
        print(f"data stage: {len(errors)} of {len(rows)} episodes could not be loaded (the notes above say why); "
              f"exit code 1. The table and run.json are in {out}")
    return DataStageResult(table=table, exit_code=code)


def format_data_table(table: pd.DataFrame, dataset: str, streams: str, min_length: int) -> str:
    """The table with its notes numbered below it, so that long reasons do not widen it."""
    notes: list[str] = []
    marks = []
    for note in table["note"]:
        if not note:
            marks.append("")
            continue
        if note not in notes:
            notes.append(note)
        marks.append(f"[{notes.index(note) + 1}]")
    shown = table.drop(columns=["dataset", "note"]).assign(note=marks)
    shown["paper_frames"] = shown["paper_frames"].map(lambda v: "" if pd.isna(v) else str(int(v)))
    for column in shown.columns:  # counts print as counts, blank where an episode failed
        if column in ("frames", "reference_segments", "kept") or column.startswith("short_"):
            shown[column] = shown[column].map(lambda v: "" if pd.isna(v) else str(int(v)))
    shown = shown.fillna("")
    failed = int((table["motion"] == "ERROR").sum())
    every = f"; every episode failed ({failed} of {len(table)}): see the notes" if failed == len(table) > 0 else ""
    lines = [f"dataset {dataset}: {len(table)} episodes; reference streams '{streams}'; "
             f"short = under {min_length} frames{every}", shown.to_string(index=False)]
    lines += [f"[{i + 1}] {n}" for i, n in enumerate(notes)]
    return "\n".join(lines)
