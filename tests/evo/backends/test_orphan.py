"""A worker whose driver died while it was starting ends at once (issue 26).

On a loaded machine a spawned worker takes seconds to start; a driver killed in that time left
workers that read their new parent (init or a subreaper) as their driver and lived on. The
driver now passes its pid (:func:`evo.backends.orphan.exit_with_parent`).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from evo.backends.orphan import ORPHAN_EXIT_CODE

ROOT = Path(__file__).resolve().parents[3]
#: a worker that starts the watch with the driver pid it was given, then works for a minute
WORKER = "import sys, time\nfrom evo.backends.orphan import exit_with_parent\n"
WORKER += "exit_with_parent(int(sys.argv[1]))\ntime.sleep(60)\n"


def _worker(driver: int) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", WORKER, str(driver)], cwd=ROOT, env=env)


def test_a_worker_whose_driver_died_before_it_started_ends_at_once():
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # the driver, dead before the worker starts: not the worker's parent
    worker = _worker(gone.pid)
    try:
        assert worker.wait(timeout=60) == ORPHAN_EXIT_CODE
    finally:
        worker.kill()


def test_a_worker_whose_driver_lives_keeps_working():
    worker = _worker(os.getpid())  # this process is its parent, alive
    try:
        try:
            worker.wait(timeout=3)
        except subprocess.TimeoutExpired:
            pass
        assert worker.poll() is None
    finally:
        worker.kill()
        worker.wait(timeout=30)
