"""Worker processes that end with their driver (issue 26).

A process pool's workers outlive a driver killed with SIGKILL: nothing tells them, and they
stayed for minutes. :func:`exit_with_parent`, called in a pool's initializer, starts a daemon
thread that checks every :data:`POLL_SECONDS` whether the worker's parent changed (a dead
parent's children are re-parented, to init or a subreaper) and then ends the worker at once
(``os._exit``). With the ``forkserver`` start method the parent is the fork server, which
itself ends when the driver dies. Polling ``os.getppid()`` works on every POSIX system, unlike
Linux's ``PR_SET_PDEATHSIG``, which fires when the parent *thread* that started the worker ends.
The driver passes its pid: a worker still starting when the driver died (on a loaded machine,
seconds) would otherwise take its new parent for its driver and live on.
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


def exit_with_parent(
    driver: int | None = None, poll_seconds: float = POLL_SECONDS
) -> threading.Thread:
    """Start the watch in this (worker) process; returns its daemon thread.

    Args:
        driver: the pid of the process that started this one (``spawn``: the driver), passed
            from there. A worker whose driver died while it was starting (its parent is then
            already init or a subreaper) ends at once: read here, its parent would look alive.
            None (``forkserver``: the parent is the fork server) watches the parent it has.
        poll_seconds: how often the parent is checked.
    """
    parent = os.getppid()
    if driver is not None and parent != driver:
        os._exit(ORPHAN_EXIT_CODE)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_seconds)
        os._exit(ORPHAN_EXIT_CODE)

    thread = threading.Thread(target=watch, name="exit-with-parent", daemon=True)
    thread.start()
    return thread
