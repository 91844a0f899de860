"""A private Ray listens on loopback only, even when the user imported Ray before the backend."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

# Runs in a fresh interpreter: Ray imported first (as a library user might), then a private Ray
# started by RayBackend; prints the listening TCP sockets of this process and its descendants.
SCRIPT = r"""
import json, os, re, subprocess
import ray  # imported before the backend, and before anything sets the loopback switch
import numpy as np
from evo.backends.ray import RayBackend
from problems.benchmarks import get_problem

def descendants(root):
    children = {}
    for d in filter(str.isdigit, os.listdir("/proc")):
        try:
            ppid = int(open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1])
        except OSError:
            continue
        children.setdefault(ppid, []).append(int(d))
    found, todo = {root}, [root]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found

problem = get_problem("zdt1")
backend = RayBackend(workers=2)
backend.start(problem)
backend.evaluate(np.zeros((4, problem.layout.n_genes), dtype=np.int64))
pids = descendants(os.getpid())
listening = []
for line in subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True).stdout.splitlines():
    owners = {int(p) for p in re.findall(r"pid=(\d+)", line)}
    if owners & pids:
        listening.append([line.split()[3], re.findall(r'\("([^"]+)"', line)])
backend.close()
print(json.dumps(listening))
"""


def test_private_ray_started_after_import_ray_binds_loopback_only():
    env = {k: v for k, v in os.environ.items() if k != "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"}
    env.update(RAY_AUTH_MODE="disabled", RAY_USAGE_STATS_ENABLED="0", PYTHONPATH=str(ROOT))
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
    names = {name for _, owners in listening for name in owners}
    assert {"gcs_server", "raylet"} <= names, listening  # the check saw Ray's processes
    for address, owners in listening:
        host = address.rsplit(":", 1)[0]
        assert host in ("127.0.0.1", "[::1]", "[::ffff:127.0.0.1]"), (address, owners)
