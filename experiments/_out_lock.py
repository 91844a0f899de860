"""One run at a time in an output directory (issue 26).

Two ``identify`` runs into one ``--out`` used to delete each other's checkpoint, both exiting
0 with only the second run's results left. :func:`lock_output_dir` takes an exclusive
``flock`` on ``<out>/.lock`` for the life of the process: the kernel drops it when the process
ends, however it ends, so a lock never outlives its run (no stale lock to break).
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from experiments._cli import UserError

__all__ = ["LOCK_NAME", "check_output_dir", "lock_output_dir", "output_locks_released"]

#: The lock file's name inside the output directory.
LOCK_NAME = ".lock"

#: Open lock files by directory: a lock lasts until :func:`output_locks_released` ends, or the
#: process does (a second run of the same process into the same directory shares it).
_HELD: dict[Path, IO[str]] = {}


def check_output_dir(out: Path, flag: str = "--out") -> None:
    """Refuse an ``out`` that is a file (checked before any work; nothing is made)."""
    if Path(out).exists() and not Path(out).is_dir():
        raise UserError(f"{flag} {out}: is a file; expected a directory (made if missing)")


def lock_output_dir(out: Path, flag: str = "--out") -> None:
    """Make ``out`` and hold its lock until this process ends.

    Raises:
        UserError: ``out`` is a file, or another live process holds its lock (its pid named).
    """
    out = Path(out)
    check_output_dir(out, flag)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f"{flag} {out}: a part of the path is a file, not a directory") from None
    if out.resolve() in _HELD:
        return
    handle = open(out / LOCK_NAME, "a+", encoding="utf-8")  # noqa: SIM115 - held until exit
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise UserError(
            f"{flag} {out}: a run is already writing there (pid {holder}); wait for it to end, "
            f"or choose another {flag}"
        ) from None
    handle.seek(0)
    handle.truncate()
    handle.write(str(os.getpid()))
    handle.flush()
    _HELD[out.resolve()] = handle


@contextmanager
def output_locks_released() -> Iterator[None]:
    """Release, on leaving, the output locks taken inside (a command's ``main`` called in a
    process that lives on: a test, a script)."""
    before = set(_HELD)
    try:
        yield
    finally:
        for path in set(_HELD) - before:
            _HELD.pop(path).close()  # closing the file drops its flock
