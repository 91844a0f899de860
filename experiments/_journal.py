"""Integrity of an Optuna journal file (``results/sweep/<study>/journal.log``) before it is used.

Optuna's :class:`~optuna.storages.journal.JournalFileBackend` appends one JSON object per line,
under its lock file, and replays the whole file to rebuild a study. Three kinds of damage matter:

* **a torn last line** (a crash in the middle of an append): Optuna skips it when reading, but
  its next append lands on the same line, and from then on every read fails with a
  ``JSONDecodeError``. :func:`check_journal` detects the missing final newline, takes the
  journal's own lock (so a concurrent append in progress is not mistaken for damage), copies
  the whole file to ``journal.log.torn-<time>-<pid>`` and only then truncates the torn tail;
  it says so on stderr.
* **a garbage line in the middle**: a :class:`~experiments._cli.UserError` naming the file and
  the line (the command exits with 2); nothing is written to the file.
* **missing lines** (the first line, which creates the study, or a line creating a trial):
  later lines then refer to a study or trial the journal never created, and Optuna would drop
  those trials without a word. Detected the same way, naming the first line that refers to
  something missing.

Only the journal's line format is relied on: a JSON object per line with an integer
``op_code``; studies and trials are numbered in the order of their creation lines.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path

from experiments._cli import UserError

__all__ = [
    "CREATE_STUDY",
    "CREATE_TRIAL",
    "LOCK_GRACE_SECONDS",
    "check_journal",
    "journal_lock",
    "repair_torn_tail",
]

#: ``op_code`` of the line that creates a study (study ids count these lines from 0).
CREATE_STUDY = 0
#: ``op_code`` of the line that creates a trial (trial ids count these lines from 0).
CREATE_TRIAL = 4

#: Seconds after which a journal lock left by a killed process is broken (Optuna's default is 30;
#: an append holds the lock for milliseconds, and a process pool that breaks terminates workers
#: that may hold it, so a shorter wait keeps a retried sweep from stalling).
LOCK_GRACE_SECONDS = 10

_ADVICE = "restore the file from a backup, or move it away to start a new study"


def repair_torn_tail(path: Path) -> Path | None:
    """Remove a torn last line of the journal ``path``, after copying the file aside.

    Returns the backup's path, or None when the file ends with a complete line. Holds the
    journal's lock while checking and truncating, so an append in progress is never cut.
    """
    path = Path(path)
    if not _ends_torn(path):
        return None
    lock = journal_lock(path)
    lock.acquire()
    try:
        if not _ends_torn(path):  # it was an append in progress, now complete
            return None
        data = path.read_bytes()
        keep = data.rfind(b"\n") + 1
        stamp = time.strftime("%Y%m%dT%H%M%S")
        backup = path.with_name(f"{path.name}.torn-{stamp}-{os.getpid()}")
        shutil.copy2(path, backup)
        with open(backup, "rb+") as f:
            os.fsync(f.fileno())
        os.truncate(path, keep)
    finally:
        lock.release()
    print(
        f"warning: {path}: its last line was cut short (a crash while writing); removed the "
        f"torn {len(data) - keep} bytes; the file as it was is kept in {backup}",
        file=sys.stderr,
        flush=True,
    )
    return backup


def journal_lock(path: Path):
    """The lock Optuna's journal backend and this module share for ``path``."""
    from optuna.storages.journal import JournalFileSymlinkLock

    return JournalFileSymlinkLock(str(path), grace_period=LOCK_GRACE_SECONDS)


def _ends_torn(path: Path) -> bool:
    size = path.stat().st_size if path.exists() else 0
    if size == 0:
        return False
    with open(path, "rb") as f:
        f.seek(size - 1)
        return f.read(1) != b"\n"


def check_journal(path: Path) -> None:
    """Repair a torn tail of the journal ``path`` and refuse a damaged one (see module doc).

    Raises:
        UserError: a line is not a journal entry, or refers to a study or trial whose creation
            line is missing; the message names the file and the line.
    """
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return
    repair_torn_tail(path)
    studies = trials = 0
    with open(path, "rb") as f:
        for number, line in enumerate(f, start=1):
            if not line.endswith(b"\n"):  # an append in progress by another process
                break
            entry = _parse_line(path, number, line)
            op = entry["op_code"]
            if number == 1 and op != CREATE_STUDY:
                raise UserError(
                    f"{path}: line 1 does not create a study (op_code {op}): the beginning of "
                    f"the journal is missing, and the trials in it cannot be read; {_ADVICE}"
                )
            for key, created, what in (
                ("study_id", studies, "study"),
                ("trial_id", trials, "trial"),
            ):
                ref = entry.get(key)
                if ref is not None and not (isinstance(ref, int) and 0 <= ref < created):
                    raise UserError(
                        f"{path}: line {number} refers to {what} {ref!r}, which no earlier line "
                        f"creates (lines are missing before it); {_ADVICE}"
                    )
            studies += op == CREATE_STUDY
            trials += op == CREATE_TRIAL


def _parse_line(path: Path, number: int, line: bytes) -> dict:
    try:
        entry = json.loads(line)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UserError(
            f"{path}: line {number} is not a journal entry ({type(err).__name__}: {err}); {_ADVICE}"
        ) from None
    if not isinstance(entry, dict) or not isinstance(entry.get("op_code"), int):
        raise UserError(
            f"{path}: line {number} is not a journal entry (expected a JSON object with an "
            f"integer 'op_code', got {line[:60]!r}); {_ADVICE}"
        )
    return entry
