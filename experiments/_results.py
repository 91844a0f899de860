"""Atomic writers for experiment outputs (text, JSON, Parquet, PNG) over :func:`evo.atomic.atomic_write`.

An interrupted command never leaves a truncated ``summary.json`` or ``trials.parquet`` behind:
a file is either the old one or the complete new one.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from evo.atomic import atomic_write

__all__ = ["atomic_write_text", "atomic_write_json", "atomic_write_parquet", "atomic_write_figure"]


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
