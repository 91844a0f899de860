"""ZDT1, ZDT2 and ZDT3 (Zitzler, Deb and Thiele 2000) on Gray-coded genomes.

``n_vars`` genes of ``bits`` bits (default 30 x 16), decision variables ``x_i = gene_i /
(2**bits - 1)`` in ``[0, 1]``; both objectives minimised:

    f1 = x_1,   g = 1 + 9 / (n - 1) * sum_{i >= 2} x_i,   f2 = g * h(f1, g)

with ``h = 1 - sqrt(f1 / g)`` (ZDT1, convex front), ``h = 1 - (f1 / g)**2`` (ZDT2, concave
front) and ``h = 1 - sqrt(f1 / g) - (f1 / g) * sin(10 pi f1)`` (ZDT3, five disconnected
pieces). The Pareto set is ``x_2 = ... = x_n = 0`` (``g = 1``), reachable exactly with gene 0.

Hypervolumes of the true fronts for the reference point (1, 1): ZDT1 ``2/3``
(``int_0^1 sqrt(f1) df1``), ZDT2 ``1/3`` (``int_0^1 f1^2 df1``); ZDT3 has no closed form
(about 1.0445, since f2 dips below 0; the tests integrate it from the five pieces).
"""

from __future__ import annotations

import numpy as np

from evo.problem import GenomeLayout
from problems.benchmarks.base import BenchmarkProblem, check_positive_int

__all__ = ["ZDT1", "ZDT2", "ZDT3", "ZDT3_FRONT_INTERVALS"]

#: The f1 intervals of ZDT3's Pareto front (the non-dominated pieces of f2 = 1 - sqrt(f1) -
#: f1 sin(10 pi f1)); the tests recompute them by brute force on a fine grid.
ZDT3_FRONT_INTERVALS = np.array(
    [
        [0.0, 0.0830015349],
        [0.1822287280, 0.2577623634],
        [0.4093136748, 0.4538821041],
        [0.6183967944, 0.6525117038],
        [0.8233317983, 0.8518328654],
    ]
)


class _ZDT(BenchmarkProblem):
    """Common part of the ZDT problems: layout, g, and the front f2 = h(f1, 1)."""

    def __init__(
        self, n_vars: int = 30, bits: int = 16, reference_point: np.ndarray | None = None
    ) -> None:
        name = type(self).__name__
        n_vars = check_positive_int(name, "n_vars", n_vars, 2)
        if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 1 <= bits <= 62:
            raise ValueError(f"{name}: bits must be an integer in [1, 62]; got {bits!r}")
        self.layout = GenomeLayout(n_genes=n_vars, bits=int(bits))
        self.objective_names = ("f1", "f2")
        self._set_reference_point(reference_point, (1.0, 1.0))

    @staticmethod
    def _h(f1: np.ndarray, g: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def objectives_of_x(self, x: np.ndarray) -> np.ndarray:
        """Objectives ``(B, 2)`` of decision variables ``x`` ``(B, n_vars)`` in ``[0, 1]``."""
        x = np.asarray(x, dtype=np.float64)
        f1 = x[:, 0]
        g = 1.0 + 9.0 * x[:, 1:].sum(axis=1) / (x.shape[1] - 1)
        return np.column_stack([f1, g * self._h(f1, g)])

    def objectives_from_genes(self, genes: np.ndarray) -> np.ndarray:
        return self.objectives_of_x(genes / float(self.layout.max_value))

    def _front_f1(self, n: int) -> np.ndarray:
        return np.linspace(0.0, 1.0, n)

    def true_front(self, n: int) -> np.ndarray:
        """``n`` points of the Pareto front (``g = 1``), f1 evenly spaced (ZDT3: over its pieces)."""
        n = check_positive_int(type(self).__name__, "n", n, 1)
        f1 = self._front_f1(n)
        return np.column_stack([f1, self._h(f1, np.ones_like(f1))])


class ZDT1(_ZDT):
    """ZDT1: convex front ``f2 = 1 - sqrt(f1)``; hypervolume 2/3 for the reference (1, 1).

    Args:
        n_vars: number of decision variables (genes), >= 2 (default 30).
        bits: bits per gene (default 16).
        reference_point: hypervolume reference point (default (1, 1)).
    """

    @staticmethod
    def _h(f1, g):
        return 1.0 - np.sqrt(f1 / g)


class ZDT2(_ZDT):
    """ZDT2: concave front ``f2 = 1 - f1**2``; hypervolume 1/3 for the reference (1, 1).

    Args:
        n_vars: number of decision variables (genes), >= 2 (default 30).
        bits: bits per gene (default 16).
        reference_point: hypervolume reference point (default (1, 1)).
    """

    @staticmethod
    def _h(f1, g):
        return 1.0 - (f1 / g) ** 2


class ZDT3(_ZDT):
    """ZDT3: front of five disconnected pieces of ``f2 = 1 - sqrt(f1) - f1 sin(10 pi f1)``.

    Args:
        n_vars: number of decision variables (genes), >= 2 (default 30).
        bits: bits per gene (default 16).
        reference_point: hypervolume reference point (default (1, 1)).
    """

    @staticmethod
    def _h(f1, g):
        r = f1 / g
        return 1.0 - np.sqrt(r) - r * np.sin(10.0 * np.pi * f1)

    def _front_f1(self, n: int) -> np.ndarray:
        # n points spread over the pieces in proportion to their f1 widths, ends included
        lo, hi = ZDT3_FRONT_INTERVALS.T
        s = np.linspace(0.0, (hi - lo).sum(), n)
        offset = np.concatenate([[0.0], np.cumsum(hi - lo)])
        piece = np.clip(np.searchsorted(offset, s, side="right") - 1, 0, len(lo) - 1)
        return np.minimum(lo[piece] + (s - offset[piece]), hi[piece])
