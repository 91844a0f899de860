"""How values appear in error messages: as a user typed them, never as NumPy reprs.

``f"{value!r}"`` of a NumPy scalar shows ``np.float64(0.06)`` (NumPy >= 2); :func:`shown` gives
``0.06``, the repr of the equivalent Python value (arrays as lists), for every message that
quotes a value a user gave or a data set holds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["shown"]


def shown(value: Any) -> str:
    """``repr`` of ``value`` with NumPy scalars and arrays turned into Python values first."""
    if isinstance(value, np.generic | np.ndarray):
        value = value.tolist()
    return repr(value)
