"""Atomic file writes: a reader sees the old complete file or the new complete file, never a part.

The one implementation behind every result, data set, model, figure and checkpoint the project
writes: the content goes to a temporary file in the destination's directory, is flushed to disk,
and is renamed over the destination with :func:`os.replace` (atomic on POSIX and Windows). The
file gets ordinary permissions (``0o666`` minus the umask), not :func:`tempfile.mkstemp`'s private
``0o600``.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_write"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], write: Callable[[BinaryIO], object]) -> Path:
    """Call ``write(fh)`` on a binary file handle, then move the file onto ``path``.

    ``write`` may be e.g. ``lambda fh: df.to_parquet(fh)``, ``lambda fh: fig.savefig(fh,
    format="png")`` or ``lambda fh: fh.write(text.encode())``. The directory must exist. On any
    error the temporary file is removed and ``path`` is left as it was.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
