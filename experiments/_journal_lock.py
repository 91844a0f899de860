"""The journal's lock: Optuna's symlink lock, made safe to take over from a writer that died.

Optuna's :class:`~optuna.storages.journal.JournalFileSymlinkLock` is a symbolic link
``<journal>.lock``; a link left by a killed writer can only be told from a live one by its age,
so it is broken after a grace period, and every writer waits that long. Breaking by a pid in the
lock instead is not safe: two waiters can both see the pid dead, and the second removes the new
link of the first.

:class:`JournalLock` takes two locks, in this order:

1. an exclusive ``flock`` on ``<journal>.flock-<boot id>``, this machine's lock (``boot id``:
   the running kernel's ``/proc/sys/kernel/random/boot_id``). Every writer of this machine holds
   it while it holds the link, and the kernel drops it when the writer dies, however it dies;
2. the link ``<journal>.lock``, pointing to that file. It keeps out writers on other machines
   sharing the journal, and plain Optuna processes, which know only the link.

A link pointing to this machine's file, found by a writer holding this machine's ``flock``, was
left by a writer of this machine that died (a live one would still hold the ``flock``): it is
taken over at once, and only the ``flock``'s holder can do that, so two waiters never both take
it. Any other link (another machine's writer, an Optuna process, an older version of this code)
is broken after :data:`LOCK_GRACE_SECONDS` without change, as before. Its age is read with
``lstat`` (the link itself): Optuna's lock reads it with ``stat``, which fails once the link's
target is gone, and then retries at once, forever, at 100 % CPU.

The ``flock`` file is never deleted (deleting a lock file someone waits on would let two
processes lock two different files); a writer that finds the file replaced under it locks the
new one. Where ``flock`` is unsupported (some network file systems) or there is no boot id,
only the link is used, with the grace period.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
import time
import uuid
from pathlib import Path

__all__ = ["LOCK_GRACE_SECONDS", "JournalLock", "journal_lock"]

#: Seconds after which a journal lock link not made by a writer of this machine (an Optuna
#: process, a writer on another machine) is broken when unchanged (Optuna's default is 30; an
#: append holds the lock for milliseconds).
LOCK_GRACE_SECONDS = 10

_BOOT_ID = Path("/proc/sys/kernel/random/boot_id")
#: errnos of a file system that cannot ``flock``
_NO_FLOCK = {errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS}


def _boot_id() -> str | None:
    try:
        return _BOOT_ID.read_text().strip().replace("-", "") or None
    except OSError:
        return None


class JournalLock:
    """The lock of the journal ``path`` (see the module doc): ``acquire()``, then ``release()``."""

    def __init__(self, path: Path) -> None:
        self._target = str(path)
        self._lock_file = self._target + ".lock"
        boot = _boot_id()
        self._host_file = f"{self._target}.flock-{boot}" if boot else None
        self._host_fd: int | None = None

    def acquire(self) -> bool:
        """Take this machine's ``flock``, then the link, waiting as needed. Returns True."""
        host = self._lock_host()
        try:
            self._take_link(host)
        except BaseException:  # an interrupt while waiting: never keep the flock
            self._unlock_host()
            raise
        if host:
            # the target's mtime changes with every holder: an Optuna process waiting on the
            # link (it stat()s the target) never takes a busy lock for a stale one
            with contextlib.suppress(OSError):  # another user's file: not ours to touch
                os.utime(self._host_fd)
        return True

    def _points_to_host_file(self) -> bool:
        """Whether the link in place leads to the file whose ``flock`` this process holds."""
        try:
            target = os.stat(self._lock_file)
        except OSError:  # dangling, or gone
            return False
        held = os.fstat(self._host_fd)
        return (target.st_dev, target.st_ino) == (held.st_dev, held.st_ino)

    def _take_link(self, host: bool) -> None:
        """Create the link, breaking a dead writer's (see the module doc)."""
        link_target = self._host_file if host else self._target
        delay = 0.001
        seen = None  # (mtime, time first seen) of a foreign link in place
        while True:
            try:
                os.symlink(link_target, self._lock_file)
                return
            except FileExistsError:
                pass
            try:
                mtime = os.lstat(self._lock_file).st_mtime
            except FileNotFoundError:  # released in between: try again at once
                continue
            if host and self._points_to_host_file():
                self._remove()  # left by a writer of this machine that died
                continue
            now = time.monotonic()
            if seen is None or seen[0] != mtime:
                seen = (mtime, now)
            elif now - seen[1] > LOCK_GRACE_SECONDS:
                print(
                    f"warning: {self._lock_file}: a journal lock unchanged for "
                    f"{LOCK_GRACE_SECONDS} s (its writer died); breaking it",
                    file=sys.stderr,
                    flush=True,
                )
                self._remove()
                seen = None
                continue
            time.sleep(delay)
            delay = min(2 * delay, 0.5)

    def release(self) -> None:
        """Remove the link (renamed first, so a concurrent breaker cannot remove a new one),
        then drop this machine's ``flock``."""
        try:
            if not self._remove():
                raise RuntimeError(f"{self._lock_file}: not holding the journal lock")
        finally:
            self._unlock_host()

    def _lock_host(self) -> bool:
        """Hold this machine's ``flock`` (blocking); False where ``flock`` cannot be used."""
        if self._host_file is None:
            return False
        while True:
            fd = os.open(self._host_file, os.O_RDONLY | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError as err:
                os.close(fd)
                if err.errno in _NO_FLOCK:
                    self._host_file = None
                    return False
                raise
            except BaseException:  # an interrupt while waiting
                os.close(fd)
                raise
            try:
                current = os.stat(self._host_file)
            except FileNotFoundError:
                current = None
            held = os.fstat(fd)
            if current is not None and (current.st_dev, current.st_ino) == (
                held.st_dev,
                held.st_ino,
            ):
                self._host_fd = fd
                return True
            os.close(fd)  # the file was replaced while we waited: lock the one in place

    def _unlock_host(self) -> None:
        if self._host_fd is not None:
            fd, self._host_fd = self._host_fd, None
            os.close(fd)  # closing the only descriptor of the open file drops its flock

    def _remove(self) -> bool:
        aside = f"{self._lock_file}.{uuid.uuid4().hex}.rename"
        try:
            os.rename(self._lock_file, aside)
        except FileNotFoundError:
            return False
        os.unlink(aside)
        return True


def journal_lock(path: Path) -> JournalLock:
    """The lock Optuna's journal backend and :mod:`experiments._journal` share for ``path``."""
    return JournalLock(Path(path))
