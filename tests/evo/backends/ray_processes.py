"""Finding and stopping the Ray processes a test started, and only those.

Tests that start their own Ray (``ray start --head``, a ``ray.cluster_utils.Cluster`` in a
subprocess) start it in a new process group (``start_new_session=True``) with a private
temporary directory: Ray's servers name the directory on their command lines, and its agents and
workers (which rename themselves ``ray::...``) stay in the group; that is how leftovers are
found. Nothing here uses ``ray stop``, which would stop every Ray on the machine, including
other users'.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

#: how ``ss`` shows a local address on the loopback interface (IPv4, IPv6, IPv4-mapped IPv6)
LOOPBACK_HOSTS = ("127.0.0.1", "[::1]", "[::ffff:127.0.0.1]")


def proc_files(name: str) -> Iterator[tuple[int, str]]:
    """``(pid, text)`` of ``/proc/<pid>/<name>`` for every process still there."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                yield int(entry.name), (entry / name).read_bytes().decode(errors="replace")
            except OSError:
                pass


def processes_mentioning(text: str) -> list[int]:
    """Pids whose command line contains ``text`` (read from /proc; nothing is signalled)."""
    return [pid for pid, cmdline in proc_files("cmdline") if text in cmdline]


def stat_fields(stat: str) -> list[str]:
    """The fields of a ``/proc/<pid>/stat`` line after the command name (state, ppid, pgrp...)."""
    return stat.rsplit(")", 1)[1].split()


def descendants(root: int) -> set[int]:
    """``root`` and every process descended from it (read from /proc)."""
    children: dict[int, list[int]] = {}
    for pid, stat in proc_files("stat"):
        children.setdefault(int(stat_fields(stat)[1]), []).append(pid)
    found, todo = {root}, [root]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def listening_sockets(pids: set[int]) -> list[list]:
    """``[address, process name, pid]`` of each TCP socket on which one of ``pids`` listens."""
    found = []
    ss = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True).stdout
    for line in ss.splitlines():
        for name, pid in re.findall(r'\("([^"]+)",pid=(\d+)', line):
            if int(pid) in pids:
                found.append([line.split()[3], name, int(pid)])
    return found


def processes_in_group(pgid: int) -> list[int]:
    """Pids of the live (not zombie) processes in process group ``pgid`` (read from /proc)."""
    return [
        pid
        for pid, stat in proc_files("stat")
        if stat_fields(stat)[0] != "Z" and int(stat_fields(stat)[2]) == pgid
    ]


def leftover_processes(leader: subprocess.Popen, temp_dir: str) -> list[int]:
    """Processes of a Ray this test started that are still alive (see the module docstring)."""
    return sorted(set(processes_in_group(leader.pid)) | set(processes_mentioning(temp_dir)))


def stop_process_group(leader: subprocess.Popen, temp_dir: str) -> None:
    """Stop a process group this test started (``start_new_session=True``) and its Ray.

    SIGTERM to the group, then SIGKILL to the group and to any process still naming
    ``temp_dir`` (a Ray server of this test that left the group); returns when none is left
    (or after the grace periods).
    """
    # A blocking `ray start --head` and the GCS ignore SIGTERM; SIGTERM lets a raylet stop its
    # workers, SIGKILL then ends whatever is left.
    for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(leader.pid, sig)
        except ProcessLookupError:
            pass
        if sig == signal.SIGKILL:
            for pid in leftover_processes(leader, temp_dir):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and (
            leader.poll() is None or leftover_processes(leader, temp_dir)
        ):
            time.sleep(0.2)
        if leader.poll() is not None and not leftover_processes(leader, temp_dir):
            return
