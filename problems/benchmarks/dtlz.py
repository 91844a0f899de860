"""DTLZ2 (Deb, Thiele, Laumanns and Zitzler 2002) on Gray-coded genomes.

``n_vars`` genes of ``bits`` bits (default 12 x 16) give ``x_i = gene_i / (2**bits - 1)`` in
``[0, 1]``; with ``M`` objectives (default 3) and ``k = n_vars - M + 1`` distance variables,

    g = sum_{i > M - 1} (x_i - 1/2)^2
    f_1 = (1 + g) cos(x_1 pi/2) ... cos(x_{M-2} pi/2) cos(x_{M-1} pi/2)
    f_j = (1 + g) cos(x_1 pi/2) ... cos(x_{M-j} pi/2) sin(x_{M-j+1} pi/2),   j = 2 .. M
    f_M = (1 + g) sin(x_1 pi/2)

all minimised. The Pareto front is the positive orthant of the unit sphere, ``sum f_j^2 = 1``
(``g = 0``). ``x = 1/2`` is not a grid point of an odd denominator ``2**bits - 1``, so the best
reachable ``g`` is ``k (2**bits - 1)^-2 / 4`` (about 6e-10 for 16 bits). The hypervolume of the
front for the reference point ``(1, ..., 1)`` is the unit cube minus the unit ball's orthant,
``1 - pi^(M/2) / Gamma(M/2 + 1) / 2^M``; for ``M = 3``: ``1 - pi/6``.
"""

from __future__ import annotations

import math

import numpy as np

from evo.problem import GenomeLayout
from problems.benchmarks.base import BenchmarkProblem, check_positive_int

__all__ = ["DTLZ2"]


class DTLZ2(BenchmarkProblem):
    """DTLZ2: spherical front ``sum_j f_j^2 = 1``.

    Args:
        n_vars: number of decision variables (genes), >= n_objectives (default 12).
        n_objectives: M >= 2 (default 3).
        bits: bits per gene (default 16).
        reference_point: hypervolume reference point (default all ones).
    """

    def __init__(
        self,
        n_vars: int = 12,
        n_objectives: int = 3,
        bits: int = 16,
        reference_point: np.ndarray | None = None,
    ) -> None:
        m = check_positive_int("DTLZ2", "n_objectives", n_objectives, 2)
        n_vars = check_positive_int("DTLZ2", "n_vars", n_vars, m)
        if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 1 <= bits <= 62:
            raise ValueError(f"DTLZ2: bits must be an integer in [1, 62]; got {bits!r}")
        self.layout = GenomeLayout(n_genes=n_vars, bits=int(bits))
        self.objective_names = tuple(f"f{j + 1}" for j in range(m))
        self._set_reference_point(reference_point, np.ones(m))

    def objectives_of_x(self, x: np.ndarray) -> np.ndarray:
        """Objectives ``(B, M)`` of decision variables ``x`` ``(B, n_vars)`` in ``[0, 1]``."""
        x = np.asarray(x, dtype=np.float64)
        m = self.n_objectives
        g = ((x[:, m - 1 :] - 0.5) ** 2).sum(axis=1)
        theta = x[:, : m - 1] * (np.pi / 2)
        # f_j = (1 + g) prod_{i < M - j} cos(theta_i) * (sin(theta_{M-j}) if j > 1)
        cos_prod = np.cumprod(np.cos(theta), axis=1)  # cos_prod[:, i] = prod_{l <= i} cos
        out = np.empty((x.shape[0], m))
        out[:, 0] = cos_prod[:, m - 2]
        for j in range(2, m + 1):  # loop over objectives, not individuals
            k = m - j  # number of cosine factors
            lead = cos_prod[:, k - 1] if k > 0 else 1.0
            out[:, j - 1] = lead * np.sin(theta[:, k])
        return out * (1.0 + g)[:, None]

    def objectives_from_genes(self, genes: np.ndarray) -> np.ndarray:
        return self.objectives_of_x(genes / float(self.layout.max_value))

    def true_front(self, n: int) -> np.ndarray:
        """``n`` deterministic points spread uniformly by area over the front.

        For M = 3 a golden-ratio (Kronecker) sequence is mapped to the sphere octant by the
        area-preserving map ``f_3 = u``, azimuth ``pi/2 * v``; for other M, points of a
        Kronecker sequence in the angles (not area-uniform, but on the front).
        """
        n = check_positive_int("DTLZ2", "n", n, 1)
        m = self.n_objectives
        k = np.arange(n) + 0.5
        if m == 3:
            z = k / n
            phi = np.pi / 2 * ((np.arange(n) * (math.sqrt(5.0) - 1) / 2) % 1.0)
            r = np.sqrt(1.0 - z**2)
            return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
        alphas = np.sqrt(np.array([2.0, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0, 19.0, 23.0, 29.0]))
        if m - 1 > alphas.size:
            alphas = np.sqrt(np.arange(2, m + 1) * 1.0 + 0.1)
        u = (np.arange(n)[:, None] * alphas[: m - 1] + 0.5) % 1.0
        x = np.concatenate([u, np.full((n, self.layout.n_genes - m + 1), 0.5)], axis=1)
        return self.objectives_of_x(x)
