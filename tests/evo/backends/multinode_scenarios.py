"""Runs on a simulated three-node Ray cluster; prints what happened as one ``RESULT`` JSON line.

Run by ``test_multinode.py`` in a fresh interpreter (``python -m multinode_scenarios WORKDIR``)
with a private ``RAY_TMPDIR``, so this cluster neither meets nor disturbs the test session's
local Ray or anyone else's. The cluster is ``ray.cluster_utils.Cluster``: a head node (the
driver's) and two worker nodes, one CPU each, all on 127.0.0.1, each with its own raylet, object
store and worker processes, as on separate machines. Both runs connect the way the commands'
``--ray-address`` does (:func:`evo.backends.ray.init_ray` with the head's GCS address).

* ``identify``: one small quadrotor identification (the paper's method on the paper's data,
  sampled every 0.02 s) serially, on the cluster, and on the cluster with a worker node removed
  while it evaluates a batch of generation 2 or later;
* ``sweep``: six sweep-like tasks (small GA runs) through :func:`experiments._parallel.map_tasks`
  on the cluster (a fresh third node added first), a worker node removed while it runs one.

The problem is wrapped in :class:`cluster_probes.NodeProbe`, so the event logs show which node
evaluated each batch and which processes unpickled the problem.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import ray
from cluster_probes import NodeProbe, probe_task, read_events, zdt1_run_digest
from ray.cluster_utils import Cluster
from ray_processes import descendants, listening_sockets

import evo
from evo.backends.ray import RayBackend
from evo.config import Termination
from experiments._parallel import map_tasks
from problems.quadrotor.physics import simulate_dataset
from problems.quadrotor.problem import QuadrotorProblem

#: seconds the node remover waits for a task to pause before giving up
REMOVAL_DEADLINE = 180.0


class NodeRemover(threading.Thread):
    """Removes (kills, not gracefully) the node whose task logged ``paused`` in ``log_path``."""

    def __init__(self, cluster: Cluster, log_path: Path) -> None:
        super().__init__(daemon=True)
        self.cluster = cluster
        self.log_path = str(log_path)
        self.removed: dict | None = None

    def run(self) -> None:
        deadline = time.monotonic() + REMOVAL_DEADLINE
        while time.monotonic() < deadline:
            paused = [e for e in read_events(self.log_path) if e["event"] == "paused"]
            if paused:
                node = next(n for n in self.cluster.worker_nodes if n.node_id == paused[0]["node"])
                start = time.monotonic()
                self.cluster.remove_node(node, allow_graceful=False)
                self.removed = {
                    "node": node.node_id,
                    "key": paused[0]["key"],
                    "seconds_to_remove": time.monotonic() - start,
                    "at": time.time(),
                }
                return
            time.sleep(0.05)


def run_digest(result: evo.RunResult) -> str:
    """SHA-256 of a run's final genomes, genes, objectives and front (bit for bit)."""
    h = hashlib.sha256()
    for array in (result.genomes, result.genes, result.objectives, result.front_genes,
                  result.front_objectives):  # fmt: skip
        h.update(np.ascontiguousarray(array).tobytes())
    return h.hexdigest()


def identify_scenario(cluster: Cluster, workdir: Path) -> dict:
    problem = QuadrotorProblem.from_dataset(simulate_dataset("paper", dt=0.02), max_nfev=2)
    run = {
        "config": evo.preset("nemes2016").replace(islands=2, island_size=8),
        "termination": Termination(generations=5),
        "seed": 3,
    }
    serial = evo.run(problem=problem, **run)
    seconds = {"serial": serial.wall_seconds}
    clean_log, fault_log = workdir / "identify-clean.log", workdir / "identify-fault.log"
    listening: list[list] = []

    def record_listening(report: evo.GenerationReport) -> None:
        if report.generation == 1:  # every node's servers and workers are up
            listening.extend(listening_sockets(descendants(os.getpid())))

    with RayBackend(workers=3, address=cluster.address) as backend:
        probe = NodeProbe(problem, str(clean_log))
        clean = evo.run(problem=probe, backend=backend, callbacks=[record_listening], **run)
    seconds["clean"] = clean.wall_seconds

    marker = workdir / "identify-pause"

    def arm(report: evo.GenerationReport) -> None:
        if report.generation == 1:  # from generation 2 on, a worker node's batch pauses
            marker.touch()

    remover = NodeRemover(cluster, fault_log)
    remover.start()
    probe = NodeProbe(problem, str(fault_log), str(marker), cluster.head_node.node_id)
    with RayBackend(workers=3, address=cluster.address) as backend:
        faulty = evo.run(problem=probe, backend=backend, callbacks=[arm], **run)
    seconds["faulty"] = faulty.wall_seconds
    remover.join(timeout=1.0)
    runs = {"serial": serial, "clean": clean, "faulty": faulty}
    return {
        "digest": {name: run_digest(result) for name, result in runs.items()},
        "evaluations": {name: result.evaluations for name, result in runs.items()},
        "events": {"clean": read_events(str(clean_log)), "faulty": read_events(str(fault_log))},
        "removed": remover.removed,
        "run_seconds": seconds,
        "listening": listening,
    }


def sweep_scenario(cluster: Cluster, workdir: Path) -> dict:
    cluster.add_node(num_cpus=1)  # back to three nodes
    cluster.wait_for_nodes(timeout=120)
    log, marker = workdir / "sweep.log", workdir / "sweep-pause"
    marker.touch()  # the first task to start on a worker node pauses
    calls = [(i, 100 + i, str(log), str(marker), cluster.head_node.node_id) for i in range(6)]
    remover = NodeRemover(cluster, log)
    remover.start()
    results = map_tasks(probe_task, calls, backend="ray", workers=3, address=cluster.address)
    remover.join(timeout=1.0)
    return {
        "results": results,
        "expected": [zdt1_run_digest(seed) for _, seed, *_ in calls],
        "events": read_events(str(log)),
        "removed": remover.removed,
        "nodes": [n.node_id for n in cluster.list_all_nodes()],
    }


def main(workdir: Path) -> None:
    start = time.monotonic()
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "include_dashboard": False},
        enable_token_auth=False,
    )
    try:
        for _ in range(2):
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes(timeout=120)
        out = {
            "head": cluster.head_node.node_id,
            "workers": [n.node_id for n in cluster.worker_nodes],
            "seconds": {"cluster_up": time.monotonic() - start},
        }
        for name, scenario in (("identify", identify_scenario), ("sweep", sweep_scenario)):
            begin = time.monotonic()
            out[name] = scenario(cluster, workdir)
            out["seconds"][name] = time.monotonic() - begin
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
    print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
