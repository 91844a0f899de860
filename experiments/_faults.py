"""Fault injection for the sweep's fault tests: a trial that finds a marker file misbehaves once.

``SweepSettings.faults`` holds ``(kind, path)`` pairs (the hidden ``--fault KIND=PATH`` option of
``python -m experiments.sweep``). The first trial to start while ``path`` exists claims it
(an atomic rename to ``path.claimed``, so exactly one trial does), writes its number and
parameters into the claimed file, and then

* ``kill``: SIGKILLs its own process (a worker killed by the OOM killer, or, with the serial
  backend, the driver itself);
* ``hang``: sleeps for :data:`HANG_SECONDS` (a slow trial, to interrupt).

Never used outside tests.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Sequence

__all__ = ["FAULT_KINDS", "HANG_SECONDS", "inject_faults"]

FAULT_KINDS = ("kill", "hang")
HANG_SECONDS = 120.0


def inject_faults(faults: Sequence[tuple[str, str]], trial) -> None:
    """Act on the first fault marker of ``faults`` that this ``trial`` manages to claim."""
    for kind, path in faults:
        claimed = f"{path}.claimed"
        try:
            os.rename(path, claimed)
        except FileNotFoundError:
            continue
        with open(claimed, "w") as f:
            json.dump({"number": trial.number, "params": trial.params, "pid": os.getpid()}, f)
            f.flush()
            os.fsync(f.fileno())
        if kind == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        elif kind == "hang":
            time.sleep(HANG_SECONDS)
        return
