"""Process-pool workers end promptly when their driver is killed with SIGKILL (issue 26).

After ``kill -9`` of ``identify --backend process`` or of a sweep with process workers, the
workers stayed alive for 2.5 minutes and more.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

COMMANDS = {
    # the paper's method: its workers start at once (smooth-ga's class search comes first)
    "identify": ["experiments.identify", "--method", "paper", "--generations", "500"]
    + ["--backend", "process", "--workers", "2"],
    "sweep": ["experiments.sweep", "--problem", "zdt1", "--trials", "50", "--budget", "100000"]
    + ["--generations", "300", "--task-backend", "process", "--task-workers", "2"],
}


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rpartition(")")[2].split()[1])
            children.setdefault(ppid, []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_workers_exit_when_the_driver_is_killed(tmp_path, command):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    args = [*COMMANDS[command], "--out", str(tmp_path / "out")]
    driver = subprocess.Popen(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120
        while len(workers) < 2 and time.monotonic() < deadline and driver.poll() is None:
            time.sleep(0.5)
            workers = _descendants(driver.pid)
        assert len(workers) >= 2, "the workers never started"
        time.sleep(1.0)  # let them take work
        workers = _descendants(driver.pid)
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=30)
        deadline = time.monotonic() + 20
        while any(map(_alive, workers)) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [pid for pid in workers if _alive(pid)], "workers outlived their driver"
    finally:
        for pid in workers | _descendants(driver.pid) | {driver.pid}:
            if not _alive(pid):
                continue
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
