"""Worker processes that end with their driver (issue 26).

A process pool's workers outlive a driver killed with SIGKILL: nothing tells them, and they
stayed for minutes. :func:`exit_with_parent`, called in a pool's initializer, starts a daemon
thread that checks every :data:`POLL_SECONDS` whether the worker's parent changed (a dead
parent's children are re-parented, to init or a subreaper) and then ends the worker at once
(``os._exit``). With the ``forkserver`` start method the parent is the fork server, which
itself ends when the driver dies. Polling ``os.getppid()`` works on every POSIX system, unlike
Linux's ``PR_SET_PDEATHSIG``, which fires when the parent *thread* that started the worker ends.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["ORPHAN_EXIT_CODE", "POLL_SECONDS", "exit_with_parent"]

#: How often a worker checks its parent [s].
POLL_SECONDS = 0.5
#: The exit code of a worker ended because its driver died.
ORPHAN_EXIT_CODE = 70


def exit_with_parent(poll_seconds: float = POLL_SECONDS) -> threading.Thread:
    """Start the watch in this (worker) process; returns its daemon thread."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_seconds)
        os._exit(ORPHAN_EXIT_CODE)

    thread = threading.Thread(target=watch, name="exit-with-parent", daemon=True)
    thread.start()
    return thread
