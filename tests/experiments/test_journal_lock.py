"""The journal's lock is taken over at once from a killed writer, and never held twice.

A writer killed while it holds the lock (a process pool breaking, ``kill -9``) used to leave a
lock link that every other writer waited out for 10 s (``LOCK_GRACE_SECONDS``). The lock is now
also an ``flock`` the kernel drops when its holder dies (:mod:`experiments._journal_lock`). The
grace period is set to 600 s here, so a takeover that waited it out would time these tests out.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

from experiments import _journal_lock
from experiments._journal_lock import journal_lock

ROOT = Path(__file__).resolve().parents[2]

#: takes the lock ``rounds`` times, logging when it is inside; ``hold``: keeps it the first time
WRITER = """
import os, sys, time
from experiments import _journal_lock
_journal_lock.LOCK_GRACE_SECONDS = 600
path, log, rounds, hold = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "hold"
lock = _journal_lock.journal_lock(path)
fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
print("ready", flush=True)
for _ in range(rounds):
    lock.acquire()
    os.write(fd, f"in {os.getpid()}\\n".encode())
    if hold:
        print("held", flush=True)
        time.sleep(600)
    time.sleep(0.001)
    os.write(fd, f"out {os.getpid()}\\n".encode())
    lock.release()
"""


def _writer(path: Path, log: Path, rounds: int, hold: bool) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path), str(log), str(rounds), "hold" if hold else "-"],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline() == "ready\n"
    return proc


def _kill(proc: subprocess.Popen, log: Path | None = None) -> None:
    """SIGKILL ``proc``, logging ``killing <pid>`` first (while it is still alive)."""
    if log is not None:
        with open(log, "a") as f:
            f.write(f"killing {proc.pid}\n")
    proc.kill()
    proc.wait(timeout=30)


def test_a_killed_writer_s_lock_is_taken_at_once(tmp_path, monkeypatch):
    monkeypatch.setattr(_journal_lock, "LOCK_GRACE_SECONDS", 600)
    path = tmp_path / "journal.log"
    holder = _writer(path, tmp_path / "log", 1, hold=True)
    try:
        assert holder.stdout.readline() == "held\n"
        assert os.path.islink(f"{path}.lock")
        lock = journal_lock(path)
        taken = threading.Event()
        thread = threading.Thread(target=lambda: lock.acquire() and taken.set(), daemon=True)
        thread.start()
        assert not taken.wait(1.0)  # not while its holder lives
    finally:
        _kill(holder)
    assert taken.wait(timeout=20), "the dead writer's lock was not taken over"
    lock.release()
    assert not os.path.lexists(f"{path}.lock")


def test_writers_never_hold_the_lock_together_while_holders_are_killed(tmp_path):
    """Three writers take the lock 30 times each, while two others die holding it."""
    path, log = tmp_path / "journal.log", tmp_path / "inside.log"
    first = _writer(path, log, 1, hold=True)
    assert first.stdout.readline() == "held\n"
    writers = [_writer(path, log, 30, hold=False) for _ in range(3)]
    second = _writer(path, log, 1, hold=True)  # competes with the writers
    _kill(first, log)  # the waiters race to take over its lock
    try:
        assert second.stdout.readline() == "held\n"
    finally:
        _kill(second, log)
    for writer in writers:
        assert writer.wait(timeout=60) == 0

    holder = None  # who is inside: from "in" to "out", or to "killing" (it was alive till then)
    entries = [line.split() for line in log.read_text().splitlines()]
    for kind, pid in entries:
        if kind == "in":
            assert holder is None, entries
            holder = pid
        else:
            assert holder == pid, entries
            holder = None
    assert holder is None
    assert ["killing", str(first.pid)] in entries and ["killing", str(second.pid)] in entries
    for writer in writers:
        assert entries.count(["in", str(writer.pid)]) == 30
        assert entries.count(["out", str(writer.pid)]) == 30
    lock = journal_lock(path)  # the last killed holder's lock is taken over too
    lock.acquire()
    lock.release()
    assert not os.path.lexists(f"{path}.lock")
