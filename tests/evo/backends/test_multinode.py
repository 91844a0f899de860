"""Scale-out on a simulated three-node Ray cluster, with a node removed mid-run.

One cluster run (``multinode_scenarios.py``, about 30-60 s) in a fresh interpreter with a private
``RAY_TMPDIR``, so it never meets the test session's local Ray (``conftest.ray_session``) nor
another user's; the tests below read what it logged. Three nodes of one CPU each (the head, which
runs the driver, and two worker nodes), each with its own raylet, object store and workers, on
127.0.0.1. It shows that

* evaluations spread over the nodes, and each node unpickles the problem (the training data) once
  for a whole run;
* a quadrotor identification from which a worker node is removed while it evaluates a batch is
  bit-identical to the same run without the fault (and to a serial run): the fault costs exactly
  the one batch that was running there, re-run on a surviving node;
* sweep-style tasks (:func:`experiments._parallel.map_tasks`) lose no task when a node is
  removed while it runs one: the killed task is run again elsewhere, every result is right.

The cluster's processes are found by their process group and the temporary directory on their
command lines, and any left over are stopped (never ``ray stop``, which would stop every Ray on
the machine).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from ray_processes import LOOPBACK_HOSTS, leftover_processes, stop_process_group

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
TIMEOUT_SECONDS = 420


@pytest.fixture(scope="module")
def cluster_run():
    """What the scenarios logged on the simulated cluster (the ``RESULT`` JSON), plus leftovers."""
    temp_dir = tempfile.mkdtemp(prefix="evo-mn-", dir="/tmp")  # short: Ray's socket paths
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_ADDRESS")}
    env.update(
        RAY_TMPDIR=temp_dir,
        RAY_AUTH_MODE="disabled",
        RAY_USAGE_STATS_ENABLED="0",
        RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0",  # every node on loopback
        PYTHONPATH=os.pathsep.join(filter(None, [str(HERE), str(ROOT), env.get("PYTHONPATH")])),
    )
    driver = subprocess.Popen(
        [sys.executable, "-m", "multinode_scenarios", temp_dir],
        cwd=HERE, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        stdout, stderr = driver.communicate(timeout=TIMEOUT_SECONDS)
    except subprocess.TimeoutExpired:
        stdout, stderr = "", "timed out"
    finally:
        left_by_driver = leftover_processes(driver, temp_dir)
        stop_process_group(driver, temp_dir)
        leftovers = leftover_processes(driver, temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
    lines = [ln for ln in stdout.splitlines() if ln.startswith("RESULT ")]
    assert driver.returncode == 0 and lines, stderr[-4000:]
    out = json.loads(lines[-1][len("RESULT ") :])
    out["leftovers"] = leftovers
    out["left_by_driver"] = left_by_driver
    return out


def events_of(events: list[dict], kind: str) -> list[dict]:
    return [e for e in events if e["event"] == kind]


def assert_one_pause_on_the_removed_node(events: list[dict], removed: dict | None) -> None:
    """Exactly one task paused, on the node that was then removed."""
    assert removed is not None, "no task paused on a worker node"
    paused = events_of(events, "paused")
    assert [(e["node"], e["key"]) for e in paused] == [(removed["node"], removed["key"])]


@pytest.mark.slow
def test_the_simulated_cluster_is_three_loopback_nodes_and_leaves_nothing_behind(cluster_run):
    nodes = {cluster_run["head"], *cluster_run["workers"]}
    assert len(nodes) == 3
    listening = cluster_run["identify"]["listening"]  # mid-run: servers, agents, workers, driver
    assert {name for _, name, _ in listening} >= {"gcs_server", "raylet"}
    assert len({pid for _, name, pid in listening if name == "raylet"}) == 3  # one per node
    for address, name, _ in listening:
        assert address.rsplit(":", 1)[0] in LOOPBACK_HOSTS, (address, name)
    assert cluster_run["leftovers"] == []


@pytest.mark.slow
def test_evaluations_spread_over_the_nodes_and_each_node_loads_the_problem_once(cluster_run):
    nodes = {cluster_run["head"], *cluster_run["workers"]}
    events = cluster_run["identify"]["events"]["clean"]
    batches = Counter(e["node"] for e in events_of(events, "batch"))
    assert set(batches) == nodes, batches  # every node evaluated batches
    loads = Counter(e["node"] for e in events_of(events, "load"))
    assert loads == Counter({node: 1 for node in nodes}), loads  # once per node, whole run
    # whichever process evaluated a batch had loaded the problem, once
    loaded_by = Counter((e["node"], e["pid"]) for e in events_of(events, "load"))
    assert set(loaded_by.values()) == {1}
    assert {(e["node"], e["pid"]) for e in events_of(events, "batch")} <= set(loaded_by)


@pytest.mark.slow
def test_a_node_removed_mid_identification_costs_only_the_retry(cluster_run):
    run = cluster_run["identify"]
    removed = run["removed"]
    assert_one_pause_on_the_removed_node(run["events"]["faulty"], removed)
    assert removed["node"] in cluster_run["workers"]
    # the result: bit-identical to the run without the fault and to the serial run
    assert run["digest"]["faulty"] == run["digest"]["clean"] == run["digest"]["serial"]
    assert (
        run["evaluations"]["faulty"] == run["evaluations"]["clean"] == run["evaluations"]["serial"]
    )
    # the cost: the one batch in flight on the removed node ran again, on a surviving node;
    # every other batch ran exactly as often as without the fault
    clean, faulty = run["events"]["clean"], run["events"]["faulty"]
    assert Counter(e["key"] for e in events_of(faulty, "batch")) == Counter(
        e["key"] for e in events_of(clean, "batch")
    )
    retried = [e for e in events_of(faulty, "batch") if e["key"] == removed["key"]]
    assert len(retried) == 1 and retried[0]["node"] != removed["node"]
    assert retried[0]["time"] > removed["at"]
    after = [e for e in faulty if e["time"] > removed["at"]]
    assert after and all(e["node"] != removed["node"] for e in after)
    # the surviving processes did not load the problem again to take over the work
    assert set(Counter((e["node"], e["pid"]) for e in events_of(faulty, "load")).values()) == {1}


@pytest.mark.slow
def test_a_node_removed_mid_sweep_loses_no_task(cluster_run):
    sweep = cluster_run["sweep"]
    removed = sweep["removed"]
    assert_one_pause_on_the_removed_node(sweep["events"], removed)
    assert removed["node"] != cluster_run["head"]
    assert removed["node"] not in sweep["nodes"]  # it is gone from the cluster
    assert sweep["results"] == sweep["expected"]  # every task's result, in submission order
    tasks = events_of(sweep["events"], "task")
    assert sorted(e["key"] for e in tasks) == list(range(len(sweep["expected"])))  # each once
    rerun = next(e for e in tasks if e["key"] == removed["key"])
    assert rerun["node"] != removed["node"] and rerun["time"] > removed["at"]
