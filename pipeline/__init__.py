"""tumbench: stages, data loading and segmenters of the TUM Kitchen segmentation harness."""

from pathlib import Path

__version__ = "0.1.0"

#: The project checkout: conf/, datasets/ (manifests and download cache) and reports/ live here.
PROJECT_ROOT = Path(__file__).resolve().parent.parent

# Registers the config resolvers of run folders (conf/config.yaml names them) wherever the
# package is imported: the CLI, a sweep's worker processes, tests that compose the config.
from pipeline import run_folder as _run_folder  # noqa: E402,F401
