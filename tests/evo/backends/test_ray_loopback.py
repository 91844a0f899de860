"""A private Ray listens on loopback only, even when the user imported Ray before the backend."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from ray_processes import LOOPBACK_HOSTS

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]

# Runs in a fresh interpreter: Ray imported first (as a library user might), then a private Ray
# started by RayBackend; prints the listening TCP sockets of this process and its descendants.
SCRIPT = r"""
import json, os
import ray  # imported before the backend, and before anything sets the loopback switch
import numpy as np
from evo.backends.ray import RayBackend
from problems.benchmarks import get_problem
from ray_processes import descendants, listening_sockets

problem = get_problem("zdt1")
backend = RayBackend(workers=2)
backend.start(problem)
backend.evaluate(np.zeros((4, problem.layout.n_genes), dtype=np.int64))
listening = listening_sockets(descendants(os.getpid()))
backend.close()
print(json.dumps(listening))
"""


def test_private_ray_started_after_import_ray_binds_loopback_only():
    env = {k: v for k, v in os.environ.items() if k != "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"}
    path = os.pathsep.join([str(ROOT), str(HERE)])  # HERE: ray_processes (no Ray import)
    env.update(RAY_AUTH_MODE="disabled", RAY_USAGE_STATS_ENABLED="0", PYTHONPATH=path)
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    listening = json.loads(proc.stdout.strip().splitlines()[-1])
    names = {name for _, name, _ in listening}
    assert {"gcs_server", "raylet"} <= names, listening  # the check saw Ray's processes
    for address, name, _ in listening:
        assert address.rsplit(":", 1)[0] in LOOPBACK_HOSTS, (address, name)
