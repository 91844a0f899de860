"""Which sweep trials are still alive: worker identity, heartbeats, and failing stale trials.

Optuna's own heartbeat (``RDBStorage(heartbeat_interval=...)``) exists for RDB storages only;
the journal file has none. This module gives every storage the same equivalent:

* the worker running a trial records who it is (user attribute ``worker_process``: host, pid and
  the process's start time, so a recycled pid is not mistaken for the worker) and refreshes a
  ``heartbeat`` user attribute (Unix time) every :data:`HEARTBEAT_SECONDS` while it runs;
* a RUNNING trial is *stale* when its worker ran on this host and that process no longer
  exists, or when its heartbeat (or, before the first one, its start) is older than
  :data:`STALE_AFTER_SECONDS` (the only test possible for a worker on another host);
* :func:`fail_stale_trials` marks stale trials FAIL with the reason in their ``error`` user
  attribute and re-queues their parameters (``study.enqueue_trial``), so the configuration a
  killed driver or worker was evaluating is evaluated by the next run.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = [
    "HEARTBEAT_SECONDS",
    "STALE_AFTER_SECONDS",
    "fail_stale_trials",
    "heartbeat",
    "stale_reason",
    "this_process",
    "trial_id",
]

#: How often a running trial refreshes its ``heartbeat`` user attribute.
HEARTBEAT_SECONDS = 30.0
#: A trial whose heartbeat is older than this is stale (four missed heartbeats).
STALE_AFTER_SECONDS = 4 * HEARTBEAT_SECONDS


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot, from /proc), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        return fields[19].decode()  # field 22 of proc(5), counted after the command name
    except (OSError, IndexError):
        return None


def this_process() -> dict[str, Any]:
    """``{"host", "pid", "start"}`` of the calling process (``start`` None without /proc)."""
    return {"host": socket.gethostname(), "pid": os.getpid(), "start": _start_time(os.getpid())}


def _process_alive(pid: int, start: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        pass
    return start is None or _start_time(pid) in (None, start)


def stale_reason(trial, now: float | None = None) -> str | None:
    """Why the RUNNING ``trial`` (a FrozenTrial) is stale, or None while it may be alive."""
    now = time.time() if now is None else now
    worker = trial.user_attrs.get("worker_process")
    if isinstance(worker, dict) and worker.get("host") == socket.gethostname():
        pid = worker.get("pid")
        if isinstance(pid, int) and not _process_alive(pid, worker.get("start")):
            return (
                f"its worker process {worker['host']}:{pid} is gone (the driver or the worker "
                "was killed)"
            )
        return None
    beat = trial.user_attrs.get("heartbeat")
    if not isinstance(beat, int | float):
        start = trial.datetime_start
        beat = start.timestamp() if start is not None else None
    if beat is not None and now - beat > STALE_AFTER_SECONDS:
        return f"no heartbeat for {now - beat:.0f} s (> {STALE_AFTER_SECONDS:.0f} s)"
    return None


def trial_id(storage, study, number: int) -> int:
    """The storage's id of trial ``number`` of ``study``."""
    study_id = storage.get_study_id_from_name(study.study_name)
    return storage.get_trial_id_from_study_id_trial_number(study_id, number)


def fail_stale_trials(study, storage) -> list[str]:
    """Fail every stale RUNNING trial of ``study`` (kept in ``storage``), re-queue its parameters.

    Returns:
        One line per trial handled, for the command to print.
    """
    import optuna

    lines = []
    now = time.time()
    for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        reason = stale_reason(trial, now)
        if reason is None:
            continue
        storage.set_trial_user_attr(
            trial_id(storage, study, trial.number), "error", f"stale RUNNING trial: {reason}"
        )
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
        note = ""
        if trial.params:
            study.enqueue_trial(
                trial.params, user_attrs={"requeued_from": trial.number}, skip_if_exists=False
            )
            note = "; its parameters are re-queued for the next trial"
        lines.append(f"trial {trial.number} was left RUNNING: {reason}; marked FAIL{note}")
    return lines


@contextmanager
def heartbeat(storage, trial_id: int, interval: float = HEARTBEAT_SECONDS) -> Iterator[None]:
    """Refresh the ``heartbeat`` user attribute of trial ``trial_id`` while the block runs."""
    storage.set_trial_user_attr(trial_id, "heartbeat", time.time())
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(interval):
            try:
                storage.set_trial_user_attr(trial_id, "heartbeat", time.time())
            except Exception:  # noqa: BLE001 - the trial finished (or the storage went away)
                return

    thread = threading.Thread(target=beat, name=f"heartbeat-trial-{trial_id}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5)
