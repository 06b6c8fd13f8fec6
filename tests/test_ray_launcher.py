"""The Ray launcher (hydra-ray-launcher, the optional extra ``ray``) on a local Ray instance.

A sweep launched on Ray at 127.0.0.1 must log every MLflow child under one sweep parent and give
the numbers of a plain run: the launcher decides where a job runs, never what it computes.
"""

from __future__ import annotations

import importlib.util

import pandas as pd
import pytest

from harness_utils import make_toy_project, run_folder, run_tumbench, sweep_folder

pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None,
    reason="hydra-ray-launcher is not installed (pip install -e '.[ray]'); the test extra leaves it out because "
           "hydra-ray-launcher 1.2 pins cloudpickle<3 while joblib 1.6 declares cloudpickle>=3, so pip reports a "
           "conflict on every install",
)]


def test_ray_multirun_on_127_0_0_1_logs_every_child_and_equals_a_plain_run(tmp_path, data_mirror):
    from mlflow.tracking import MlflowClient

    make_toy_project(tmp_path)
    ray_local = ["hydra/launcher=ray", "+hydra.launcher.ray.init.num_cpus=2",
                 "+hydra.launcher.ray.init._node_ip_address=127.0.0.1",
                 "+hydra.launcher.ray.init.include_dashboard=false"]
    out = run_tumbench(tmp_path, ["-m", *ray_local, "segmenter=toy", "segmenter.step=20,30",
                                  "dataset.episodes=[0-0,0-2]"], mirror=data_mirror, timeout=900,
                       extra_env={"RAY_USAGE_STATS_ENABLED": "0"})
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = client.get_experiment_by_name("tumbench/fig13")
    runs = client.search_runs([exp.experiment_id], max_results=100)
    sweeps = [r for r in runs if r.data.tags.get("tumbench.kind") == "sweep"]
    children = [r for r in runs if r.data.tags.get("tumbench.kind") == "child"]
    assert len(sweeps) == 1 and sweeps[0].info.status == "FINISHED"
    assert len(children) == 4  # 2 jobs x 2 episodes
    assert {c.data.tags["mlflow.parentRunId"] for c in children} == {sweeps[0].info.run_id}
    assert sorted((c.data.tags["episode"], c.data.params["segmenter.step"], c.info.status) for c in children) == [
        ("0-0", "20", "FINISHED"), ("0-0", "30", "FINISHED"), ("0-2", "20", "KILLED"), ("0-2", "30", "KILLED")]
    agg = pd.read_csv(sweep_folder(out) / "sweep_results.csv")
    plain = run_tumbench(tmp_path, ["segmenter=toy", "segmenter.step=20", "dataset.episodes=[0-0,0-2]",
                                    "tracking=none"], mirror=data_mirror)
    single = pd.read_csv(run_folder(plain) / "results.csv").set_index("episode")
    swept = agg[agg["setting"] == "segmenter.step=20"].set_index("episode")
    for col in ("n_segments", "n_similar", "similarity", "boundary_f1", "covering", "hausdorff"):
        assert swept.loc["0-0", col] == single.loc["0-0", col], col
