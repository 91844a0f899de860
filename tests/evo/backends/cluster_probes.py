"""Test-only probes that record, from inside Ray workers, where work ran and how often data loaded.

Every probe appends one JSON line per event to a shared log file (small ``O_APPEND`` writes, so
lines from concurrent processes do not interleave):

* ``load``: a process unpickled a :class:`NodeProbe` (the problem and its data arrived there);
* ``batch``: a process evaluated a batch (``key``: SHA-256 of the batch's genes);
* ``task``: a process ran :func:`probe_task` (``key``: the task's index);
* ``paused``: a process claimed the pause marker and now waits to have its node removed.

Each event carries the Ray node id, the process id and the time (``time.time()``). The *pause marker* is a file; the first
process not on the spared node that manages to delete it logs ``paused`` and sleeps, so the
driver can remove that node while the task is in flight (see ``multinode_scenarios.py``).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from evo.problem import EvaluationResult

#: seconds a paused task waits for its node to be removed (the scenario fails long before)
PAUSE_SECONDS = 300.0


def node_id() -> str:
    """The Ray node id of this process (a worker, or a connected driver)."""
    import ray

    return ray.get_runtime_context().get_node_id()


def log_event(log_path: str, event: str, **fields: object) -> None:
    """Append one event line (with this process's node id, pid and the time) to ``log_path``."""
    record = {"event": event, "node": node_id(), "pid": os.getpid(), "time": time.time()}
    line = json.dumps({**record, **fields}) + "\n"
    fd = os.open(log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def read_events(log_path: str) -> list[dict]:
    """Every event logged so far, in file order."""
    path = Path(log_path)
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def pause_if_marked(log_path: str, marker: str | None, spared_node: str | None, **fields) -> None:
    """Claim ``marker`` (delete it) unless on ``spared_node``; if claimed, log and sleep."""
    if marker is None or node_id() == spared_node:
        return
    try:
        os.remove(marker)
    except FileNotFoundError:
        return
    log_event(log_path, "paused", **fields)
    time.sleep(PAUSE_SECONDS)


def genes_key(genes: np.ndarray) -> str:
    """A short fingerprint of a batch of genes (equal batches, equal keys)."""
    return hashlib.sha256(np.ascontiguousarray(genes, dtype=np.int64).tobytes()).hexdigest()[:16]


class NodeProbe:
    """A problem wrapper that logs each unpickling and each evaluated batch, then delegates.

    Args:
        problem: the wrapped problem (its evaluation is unchanged).
        log_path: the event log (see the module docstring).
        pause_marker: optional pause-marker path checked before each batch.
        spared_node: node id on which the marker is never claimed (the driver's node).
    """

    def __init__(
        self,
        problem,
        log_path: str,
        pause_marker: str | None = None,
        spared_node: str | None = None,
    ) -> None:
        self.problem = problem
        self.log_path = log_path
        self.pause_marker = pause_marker
        self.spared_node = spared_node
        self.layout = problem.layout
        self.objective_names = problem.objective_names

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        log_event(self.log_path, "load")

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        key = genes_key(genes)
        pause_if_marked(self.log_path, self.pause_marker, self.spared_node, key=key)
        log_event(self.log_path, "batch", key=key, rows=int(genes.shape[0]))
        return self.problem.evaluate(genes)


def probe_task(
    index: int,
    seed: int,
    log_path: str,
    pause_marker: str | None = None,
    spared_node: str | None = None,
) -> str:
    """A sweep-like task: one small serial GA run on ZDT1; returns its population digest.

    Logs a ``task`` event when it starts its run (after a possible pause), so a task re-run
    after its node was removed shows up as a second ``task`` event with the same index.
    """
    pause_if_marked(log_path, pause_marker, spared_node, key=index)
    log_event(log_path, "task", key=index)
    return zdt1_run_digest(seed)


def zdt1_run_digest(seed: int) -> str:
    """The population digest of a small serial NSGA-II run on ZDT1 (a second or so)."""
    import evo
    from evo.config import Termination
    from problems.benchmarks import get_problem

    result = evo.run(
        problem=get_problem("zdt1"),
        config=evo.preset("nsga2").replace(islands=1, island_size=16),
        termination=Termination(generations=15),
        seed=seed,
    )
    return result.population_digest()
