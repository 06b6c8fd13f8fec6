"""Shared fixtures. Real-data tests read the mirror named by one environment variable.

``TUMBENCH_DATA_MIRROR`` names a directory with one folder per dataset (``tum-kitchen/``,
``mocap6/``, ``robot-demos/``): ``../shared/data`` here. Without it, real-data tests skip; under
``CI=true`` they fail instead, so CI can never pass without having read the real data.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


def _require(path: Path, what: str) -> Path:
    if path.exists():
        return path
    msg = f"real data not found: {what} ({path}); set TUMBENCH_DATA_MIRROR to the data directory"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(msg)
    pytest.skip(msg)


#: The fixtures that read the real data: a test that uses one (directly or through another
#: fixture) is marked ``realdata``, so ``-m "not realdata"`` never needs the data.
DATA_FIXTURES = {"data_mirror", "tum_dir", "mocap6_dir", "robot_demos_dir", "tssb_dir"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if DATA_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.realdata)
    # The end-to-end tests first, the longest of them (``slow(cost_s=...)``) first of all, then
    # the rest: with `-n auto` the long ones start at once and the short ones fill the gaps,
    # instead of a long one starting last and running alone at the end.
    items.sort(key=_schedule_key)


def _schedule_key(item) -> tuple[bool, float]:
    """Slow tests before the others; among them, the larger ``cost_s`` first (the sort is
    stable: otherwise collection order). ``cost_s`` is a test's CPU seconds as
    benchmarks/profile_suite.py measures them, rounded: an order, not a limit."""
    slow = item.get_closest_marker("slow")
    return slow is None, -float(slow.kwargs.get("cost_s", 0)) if slow else 0.0


@pytest.fixture(scope="session")
def data_mirror() -> Path:
    """The mirror root (the directory that holds tum-kitchen/, mocap6/, robot-demos/)."""
    value = os.environ.get("TUMBENCH_DATA_MIRROR")
    if not value:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("TUMBENCH_DATA_MIRROR is not set under CI=true: real-data tests cannot run")
        pytest.skip("TUMBENCH_DATA_MIRROR is not set")
    root = Path(value).resolve()
    # Accept the dataset folder itself as well as the root holding it.
    if (root / "labels_train.csv").exists():
        root = root.parent
    return _require(root, "mirror root")


@pytest.fixture(scope="session")
def tum_dir(data_mirror) -> Path:
    return _require(data_mirror / "tum-kitchen", "TUM Kitchen folder")


@pytest.fixture(scope="session")
def mocap6_dir(data_mirror) -> Path:
    return _require(data_mirror / "mocap6", "mocap6 folder")


@pytest.fixture(scope="session")
def robot_demos_dir(data_mirror) -> Path:
    return _require(data_mirror / "robot-demos", "robot-demos folder")


@pytest.fixture(scope="session")
def tssb_dir(data_mirror) -> Path:
    _require(data_mirror / "tssb" / "datasets" / "desc.txt", "TSSB folder")
    return data_mirror / "tssb"


def compose_config(*overrides: str, return_hydra_config: bool = False):
    """The project's full Hydra config, composed as `tumbench` would with these overrides."""
    from hydra import compose, initialize_config_dir

    from pipeline import PROJECT_ROOT

    with initialize_config_dir(config_dir=str(PROJECT_ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=return_hydra_config)


def segmenter_config(name: str) -> dict:
    """conf/segmenter/<name>.yaml as the harness resolves it (``${seed}`` filled in), without its
    search space (pipeline.search_space: not a parameter)."""
    from omegaconf import OmegaConf

    from pipeline.search_space import without_search

    # cache_dir names the Hydra job's cwd, which exists only inside a job: give it a plain path.
    segmenter = compose_config(f"segmenter={name}", "cache_dir=.cache/tumbench").segmenter
    return OmegaConf.to_container(without_search(segmenter), resolve=True)
