"""Finding and stopping the Ray processes a test started, and only those.

Tests that start their own Ray (``ray start --head``, a ``ray.cluster_utils.Cluster`` in a
subprocess) give it a private temporary directory; every process of that Ray names the directory
on its command line, which is how leftovers are found. Nothing here uses ``ray stop``, which
would stop every Ray on the machine, including other users'.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path


def processes_mentioning(text: str) -> list[int]:
    """Pids whose command line contains ``text`` (read from /proc; nothing is signalled)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text in (entry / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


def stop_process_group(leader: subprocess.Popen, temp_dir: str) -> None:
    """Stop a process group this test started (``start_new_session=True``) and its Ray.

    SIGTERM to the group, then SIGKILL to the group and to any process still naming
    ``temp_dir`` (a Ray process of this test that left the group).
    """
    # A blocking `ray start --head` and the GCS ignore SIGTERM; SIGTERM lets a raylet stop its
    # workers, SIGKILL then ends whatever is left.
    for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(leader.pid, sig)
        except ProcessLookupError:
            pass
        if sig == signal.SIGKILL:
            for pid in processes_mentioning(temp_dir):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and (
            leader.poll() is None or processes_mentioning(temp_dir)
        ):
            time.sleep(0.2)
        if leader.poll() is not None and not processes_mentioning(temp_dir):
            return
