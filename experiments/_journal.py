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

import itertools
import json
import os
import shutil
import sys
import time
from pathlib import Path

from experiments._cli import UserError
from experiments._journal_lock import LOCK_GRACE_SECONDS, journal_lock

__all__ = [
    "CREATE_STUDY",
    "CREATE_TRIAL",
    "LOCK_GRACE_SECONDS",
    "check_journal",
    "journal_backend",
    "journal_lock",
    "repair_torn_tail",
]

#: ``op_code`` of the line that creates a study (study ids count these lines from 0).
CREATE_STUDY = 0
#: ``op_code`` of the line that creates a trial (trial ids count these lines from 0).
CREATE_TRIAL = 4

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
        return _cut_torn_tail(path)  # None: it was an append in progress, now complete
    finally:
        lock.release()


def _cut_torn_tail(path: Path) -> Path | None:
    """Back up ``path`` and cut its torn last line; the caller holds the journal's lock."""
    if not _ends_torn(path):
        return None
    data = path.read_bytes()
    keep = data.rfind(b"\n") + 1
    backup = _backup(path)
    os.truncate(path, keep)
    print(
        f"warning: {path}: its last line was cut short (a crash while writing); removed the "
        f"torn {len(data) - keep} bytes; the file as it was is kept in {backup}",
        file=sys.stderr,
        flush=True,
    )
    return backup


def _backup(path: Path) -> Path:
    """A copy of ``path`` under a name no other backup has (``<name>.torn-<time>-<pid>-<n>``).

    Raises:
        UserError: the copy cannot be written (a full disk, a file size limit); the journal is
            left as it was.
    """
    stamp = time.strftime("%Y%m%dT%H%M%S")
    for number in itertools.count():
        backup = path.with_name(f"{path.name}.torn-{stamp}-{os.getpid()}-{number}")
        try:
            fd = os.open(backup, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        break
    try:
        with open(fd, "wb") as out, open(path, "rb") as src:
            shutil.copyfileobj(src, out)
            out.flush()
            os.fsync(out.fileno())
    except OSError as err:
        backup.unlink(missing_ok=True)
        raise UserError(
            f"{path}: cannot back it up before repairing it ({err.strerror or err}: {backup}); "
            "the journal is left as it was: free some space and run again"
        ) from None
    return backup


def journal_backend(path: Path):
    """Optuna's journal file backend for ``path`` that never appends onto a torn line.

    A writer that dies in the middle of an append leaves a line without its newline (and,
    until the lock is broken, its lock). Optuna's backend would append the next entry onto
    those bytes, making a line no reader can parse, for good. This backend checks the end of
    the file under the lock before every append, and cuts a torn tail (after a backup) first.
    """
    from optuna.storages.journal import JournalFileBackend

    class _Backend(JournalFileBackend):
        def append_logs(self, logs: list[dict]) -> None:
            text = "".join(json.dumps(log, separators=(",", ":")) + "\n" for log in logs)
            lock.acquire()
            try:
                _cut_torn_tail(Path(path))
                with open(path, "ab") as f:
                    f.write(text.encode("utf-8"))
                    f.flush()
                    os.fsync(f.fileno())
            finally:
                lock.release()

    lock = journal_lock(path)
    return _Backend(str(path), lock_obj=lock)


def _ends_torn(path: Path) -> bool:
    size = path.stat().st_size if path.exists() else 0
    if size == 0:
        return False
    with open(path, "rb") as f:
        f.seek(size - 1)
        return f.read(1) != b"\n"


#: The fields Optuna's journal replay reads, by ``op_code`` (Optuna 4-5: ``JournalOperation``).
_REQUIRED_FIELDS: dict[int, tuple[str, ...]] = {
    0: ("worker_id", "study_name", "directions"),  # create study
    1: ("worker_id", "study_id"),  # delete study
    2: ("worker_id", "study_id", "user_attr"),  # study user attribute
    3: ("worker_id", "study_id", "system_attr"),  # study system attribute
    4: ("worker_id", "study_id", "datetime_start"),  # create trial
    5: ("worker_id", "trial_id", "param_name", "param_value_internal", "distribution"),
    6: ("worker_id", "trial_id", "state", "values"),  # trial state and values
    7: ("worker_id", "trial_id", "step", "intermediate_value"),
    8: ("worker_id", "trial_id", "user_attr"),  # trial user attribute
    9: ("worker_id", "trial_id", "system_attr"),  # trial system attribute
    10: (),  # discard trials (written by Rustuna only; Optuna skips it)
}

_ENTRY_START = b'{"op_code":'


def check_journal(path: Path) -> None:
    """Repair a torn tail of the journal ``path`` and refuse a damaged one (see module doc).

    A line made of a torn entry followed by a whole one (what an older writer left when it
    appended onto a dead writer's torn line) is repaired in place after a backup: the torn
    bytes are overwritten with spaces, so every byte offset a live reader holds stays valid.

    Raises:
        UserError: a line is not a journal entry (not JSON, an unknown ``op_code``, a field
            missing), or refers to a study or trial whose creation line is missing; the
            message names the file and the line.
    """
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return
    repair_torn_tail(path)
    studies = trials = 0
    with open(path, "rb") as f:
        offset = 0
        for number, line in enumerate(f, start=1):
            if not line.endswith(b"\n"):  # an append in progress by another process
                break
            entry = _parse_line(path, number, line, offset)
            offset += len(line)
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


def _parse_line(path: Path, number: int, line: bytes, offset: int) -> dict:
    """The journal entry on line ``number`` (starting at byte ``offset``), checked."""
    try:
        entry = json.loads(line)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        entry = _repair_merged_line(path, number, line, offset)
        if entry is None:
            raise UserError(
                f"{path}: line {number} is not a journal entry ({type(err).__name__}: {err}); "
                f"{_ADVICE}"
            ) from None
    if not isinstance(entry, dict) or not isinstance(entry.get("op_code"), int):
        raise UserError(
            f"{path}: line {number} is not a journal entry (expected a JSON object with an "
            f"integer 'op_code', got {line[:60]!r}); {_ADVICE}"
        )
    problem = _entry_problem(entry)
    if problem:
        raise UserError(f"{path}: line {number} is not a journal entry ({problem}); {_ADVICE}")
    return entry


def _entry_problem(entry: dict) -> str | None:
    """Why ``entry`` (a JSON object with an integer ``op_code``) cannot be replayed, or None."""
    op = entry["op_code"]
    if op not in _REQUIRED_FIELDS:
        return (
            f"unknown op_code {op}: this Optuna knows {min(_REQUIRED_FIELDS)}-"
            f"{max(_REQUIRED_FIELDS)}; a newer Optuna may have written it"
        )
    missing = [key for key in _REQUIRED_FIELDS[op] if key not in entry]
    if missing:
        return f"op_code {op} without its field(s) {', '.join(map(repr, missing))}"
    return None


def _repair_merged_line(path: Path, number: int, line: bytes, offset: int) -> dict | None:
    """Repair a torn entry followed by a whole one on one line; the whole entry, or None.

    The torn bytes (a prefix of an entry that was never finished) are overwritten with spaces
    in place, under the journal's lock, after a backup of the file.
    """
    start = line.find(_ENTRY_START, 1)
    while start > 0:
        try:
            entry = json.loads(line[start:])
        except (UnicodeDecodeError, json.JSONDecodeError):
            entry = None
        if isinstance(entry, dict) and isinstance(entry.get("op_code"), int):
            if _entry_problem(entry) is None:
                break
        start = line.find(_ENTRY_START, start + 1)
    else:
        return None
    lock = journal_lock(path)
    lock.acquire()
    try:
        with open(path, "rb") as f:
            f.seek(offset)
            if f.read(len(line)) != line:  # changed under us: let the caller refuse it
                return None
        backup = _backup(path)
        with open(path, "r+b") as f:
            f.seek(offset)
            f.write(b" " * start)
            f.flush()
            os.fsync(f.fileno())
    finally:
        lock.release()
    print(
        f"warning: {path}: line {number} began with {start} bytes of an entry that was never "
        f"finished (a writer died mid-append); blanked them, the entry after them is kept; "
        f"the file as it was is kept in {backup}",
        file=sys.stderr,
        flush=True,
    )
    return entry
