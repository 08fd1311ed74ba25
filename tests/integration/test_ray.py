"""The Ray backend of the runner. Every Ray process runs inside a network namespace of its own with
only loopback (``unshare -n``), so no test traffic can leave the machine; Ray processes are cleaned
up by process group, never with ``ray stop``."""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[2]
pytest.importorskip("ray")


def _netns_ok() -> bool:
    if shutil.which("unshare") is None or os.geteuid() != 0:
        return False
    return subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0


pytestmark = pytest.mark.skipif(not _netns_ok(), reason="needs root and unshare -n (a loopback-only namespace)")


def in_netns(argv: list[str], timeout: int = 900, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``argv`` in a new network namespace with loopback up; kill its whole process group after."""
    script = "ip link set lo up && exec " + " ".join(f"'{a}'" for a in argv)
    p = subprocess.Popen(["unshare", "-n", "sh", "-c", script], cwd=REPO, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True,
                         env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0", **(env or {})})
    try:
        out, err = p.communicate(timeout=timeout)
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # raylets, GCS and workers it left behind
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def test_ray_on_one_local_node_gives_the_local_pools_bytes(tmp_path):
    import yaml

    from scenarios.model import catalogue_path, load_catalogue

    cat = {s.id: s for s in load_catalogue(catalogue_path("table1"))}
    ids = ["t1_r04_indoor_asc_30_0.8", "t1_r19_van_0_1.8"]
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump({"scenarios": [cat[i].model_copy(update={"frames": 2}).model_dump(mode="json")
                                               for i in ids]}))
    common = [sys.executable, "-m", "benchmarks.cli", "table1", "--catalogue", str(p), "--frames-scale", "1",
              "--no-progress"]
    local = subprocess.run(common + ["--workers", "2", "--out", str(tmp_path / "local")], cwd=REPO,
                           capture_output=True, text=True, timeout=900)
    assert local.returncode == 0, local.stderr[-2000:]
    ray = in_netns(common + ["--backend", "ray", "--out", str(tmp_path / "ray")])
    assert ray.returncode == 0, ray.stderr[-3000:]
    a = (tmp_path / "local" / "records.parquet").read_bytes()
    assert a == (tmp_path / "ray" / "records.parquet").read_bytes()


KILL_SCRIPT = r'''
import sys, threading, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
out = Path(sys.argv[2])
from ray.cluster_utils import Cluster
import pandas as pd
from benchmarks.runner import RunReport, run
from tests.unit.test_runner import Task, Toy

cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, "node_ip_address": "127.0.0.1"})
nodes = [cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1") for _ in range(2)]
cluster.wait_for_nodes()
import ray
ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
exp = Toy(items=tuple(Task(f"t{i:02d}") for i in range(10)), sleep_s=1.5)
def killer():
    while len(list((out / "shards").glob("*.parquet"))) < 2:
        time.sleep(0.05)
    cluster.remove_node(nodes[1])   # a worker node dies mid-sweep
    print("KILLED", len(list((out / "shards").glob("*.parquet"))), flush=True)
threading.Thread(target=killer, daemon=True).start()
rep = RunReport()
df = run(exp, out, backend="ray", progress=False, report=rep)
ref = run(Toy(items=exp.items), out.parent / "reference", progress=False)
pd.testing.assert_frame_equal(df, ref)
print("ROWS", len(df), "TASKS", df["scenario_id"].nunique(), "FAIL", len(rep.setup_failures),
      "SHARDS", len(list((out / "shards").glob("*.parquet"))), "DUP", int(df.duplicated(["scenario_id", "frame_index"]).sum()))
ray.shutdown()
cluster.shutdown()
'''


@pytest.mark.slow
def test_two_node_cluster_with_a_node_killed_mid_sweep_loses_and_doubles_nothing(tmp_path):
    script = tmp_path / "kill.py"
    script.write_text(KILL_SCRIPT)
    p = in_netns([sys.executable, str(script), str(REPO), str(tmp_path / "run")], timeout=1200)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "KILLED" in p.stdout
    assert "ROWS 30 TASKS 10 FAIL 0 SHARDS 10 DUP 0" in p.stdout, p.stdout
