"""The same grid on a two-node local Ray cluster (``ray.cluster_utils.Cluster``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadenv.sweep import run_sweep
from tests.sweep.conftest import write_spec

ray = pytest.importorskip("ray")


@pytest.mark.slow
def test_grid_on_a_two_node_cluster(tmp_path: Path) -> None:
    """Two nodes of one CPU each on 127.0.0.1: the node column names both."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        spec = write_spec(
            tmp_path / "grid.toml",
            'seeds = [0, 1]\nsearch = "grid"',
            tail='[grid]\n"env.reward.tyre" = [0.3, 0.6]\n',
        )
        res = run_sweep(spec, tmp_path / "sweep", address=cluster.address, progress=False)
        assert not ray.is_initialized()  # the driver joined the cluster and left it
        assert res.complete and [r["status"] for r in res.rows] == ["ok"] * 4
        nodes = {r["node"] for r in res.rows}
        alive = {n.node_id for n in cluster.list_all_nodes()}
        assert len(nodes) == 2 and nodes == alive
    finally:
        cluster.shutdown()
