"""Central finite differences of a vector function, for the Jacobian reference tests."""

import numpy as np


def central_differences(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``(fun(x + h e_k) - fun(x - h e_k)) / 2h`` for every coordinate k, ``(len(fun(x)), x.size)``."""
    columns = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        columns.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.stack(columns, axis=1)
