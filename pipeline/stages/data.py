"""Data stage: fetch, verify and parse every selected episode; summarise what is there."""

from __future__ import annotations

import logging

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


def summarise(episode: Episode, *, streams: str, min_length: int) -> dict:
    """One row of the data table: frames, motion or why not, reference segments and short ones."""
    ref = reference_segments(episode.labels, streams, min_length)
    motion = (f"{episode.motion.shape[0]} x {episode.motion.shape[1]}" if episode.has_motion
              else "labels only")
    return {
        "dataset": episode.dataset,
        "episode": episode.name,
        "frames": episode.n_frames,
        "paper_frames": episode.provenance.get("paper_frames"),
        "motion": motion,
        "reference_segments": len(ref.all),
        f"short_(<{min_length})": ref.n_short,
        "kept": len(ref.kept),
        "note": "; ".join(([episode.motion_unavailable] if episode.motion_unavailable else [])
                          + episode.provenance.get("rules", [])),
    }


def run_data_stage(cfg) -> pd.DataFrame:
    """Load every selected episode and print one line per episode. Returns the table."""
    dataset = build_dataset(cfg.dataset)
    rows = [summarise(ep, streams=dataset.reference_streams, min_length=cfg.matching.min_reference_length)
            for ep in dataset]
    table = pd.DataFrame(rows)
    print(format_data_table(table, dataset.name, dataset.reference_streams, cfg.matching.min_reference_length))
    return table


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
    lines = [f"dataset {dataset}: {len(table)} episodes; reference streams '{streams}'; "
             f"short = under {min_length} frames", shown.to_string(index=False)]
    lines += [f"[{i + 1}] {n}" for i, n in enumerate(notes)]
    return "\n".join(lines)
