"""Atomic writers for experiment outputs (text, JSON, Parquet, PNG) over :func:`evo.atomic.atomic_write`.

An interrupted command never leaves a truncated ``summary.json`` or ``trials.parquet`` behind:
a file is either the old one or the complete new one. :class:`OutputSet` writes a command's
outputs one by one so that a full disk costs only the files that do not fit.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evo.atomic import atomic_write
from experiments._cli import DISK_FULL_ERRNOS, UserError

__all__ = [
    "OutputSet",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_write_parquet",
    "atomic_write_figure",
]


class OutputSet:
    """A command's outputs in ``out``, written one at a time: a write that finds no room (a full
    disk, a file size limit, a quota) is recorded and the other outputs are still written, so
    the finished work is kept as far as it fits; :meth:`finish` then raises one
    :class:`~experiments._cli.UserError` naming what is missing and what was written. Any other
    error propagates at once.
    """

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.written: list[str] = []
        self.missing: dict[str, OSError] = {}

    def write(self, name: str, write: Callable[[], object]) -> bool:
        """Run ``write()`` (which writes the output ``name``); whether it was written."""
        try:
            write()
        except OSError as exc:
            self.no_room(name, exc)
            return False
        self.written.append(name)
        return True

    def no_room(self, name: str, exc: OSError) -> None:
        """Record that ``name`` could not be written for lack of room (else re-raise ``exc``)."""
        if exc.errno not in DISK_FULL_ERRNOS:
            raise exc
        if not self.missing:
            print(
                f"warning: no room to write {name} in {self.out}/ ({exc.strerror or exc}); "
                "going on with the other outputs",
                file=sys.stderr,
                flush=True,
            )
        self.missing.setdefault(name, exc)

    def finish(self) -> None:
        """Raise a one-line :class:`UserError` if an output could not be written."""
        if not self.missing:
            return
        why = next(iter(self.missing.values()))
        kept = ", ".join(self.written) if self.written else "nothing"
        raise UserError(
            f"no room to write {', '.join(self.missing)} in {self.out}/ ({why.strerror or why}: "
            f"a full disk, a file size limit or a quota); written whole: {kept}; free space "
            "and run again"
        )


def atomic_write_text(text: str, path: str | os.PathLike[str]) -> Path:
    return atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))


def atomic_write_json(obj: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``obj`` as indented JSON (NaN and inf become null)."""
    text = json.dumps(_finite(obj), indent=2, sort_keys=False, default=_default) + "\n"
    return atomic_write_text(text, path)


def atomic_write_parquet(df, path: str | os.PathLike[str]) -> Path:
    return atomic_write(path, lambda fh: df.to_parquet(fh, index=False))


def atomic_write_figure(fig, path: str | os.PathLike[str], dpi: int = 100) -> Path:
    """Render a matplotlib figure to PNG."""
    return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))


def _default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return _finite(float(value))
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "items"):
        return dict(value.items())
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float("inf") else None
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj
