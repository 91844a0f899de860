"""A GA-hard bi-objective deceptive problem: trap versus inverse trap on bit blocks.

The chromosome is ``n_blocks`` blocks of ``block_size`` bits (default 10 x 5). Each block is one
gene of the layout, and the trap acts on the bits the GA manipulates, i.e. on the gene's Gray
code ``v XOR (v >> 1)`` (:mod:`evo.encoding`). With ``u`` the number of ones in a block and
``k = block_size``, the fully deceptive trap of Deb and Goldberg (1993) is

    trap(u) = k            if u = k
            = k - 1 - u    otherwise,

whose average over schemata of low order points away from the optimum (all ones) towards the
deceptive attractor (all zeros). The bi-objective version (the trap5 / inverse-trap5 problem of
Pelikan, Sastry and Goldberg 2005, "Multiobjective hBOA, clustering, and scalability") pits the
trap against its mirror image; both objectives are normalised and minimised:

    f1 = 1 - sum_b trap(u_b) / (n_blocks k)
    f2 = 1 - sum_b trap(k - u_b) / (n_blocks k)

A block with ``0 < u < k`` adds ``(k - 1 - u, u - 1)`` to the two trap sums, less in both than
the all-zeros block's ``(k - 1, k)``, so Pareto-optimal chromosomes have every block all ones or all zeros. With
``j`` all-ones blocks, ``f = ((B - j) a, j a)``, ``a = 1 / (B k)``, ``B = n_blocks``: the front
is the ``B + 1`` points of the segment ``f1 + f2 = 1/k``. Its hypervolume for the reference
point (1, 1) is ``1 - a^2 B (B + 1) / 2``. Within a block each objective is deceptive, and each
objective's optimum (all ones for the trap, all zeros for the inverse trap) is the other's
deceptive attractor, so a GA must keep whole blocks together (linkage) to reach the
intermediate front points.
"""

from __future__ import annotations

import numpy as np

from evo.problem import GenomeLayout
from problems.benchmarks.base import BenchmarkProblem, check_positive_int

__all__ = ["DeceptiveTrap", "trap"]


def trap(u: np.ndarray, k: int) -> np.ndarray:
    """The fully deceptive trap of order ``k``: ``k`` at ``u = k``, else ``k - 1 - u``."""
    u = np.asarray(u, dtype=np.int64)
    return np.where(u == k, k, k - 1 - u)


class DeceptiveTrap(BenchmarkProblem):
    """Bi-objective trap / inverse trap on ``n_blocks`` Gray-coded blocks of ``block_size`` bits.

    Args:
        n_blocks: number of blocks B (genes), >= 1 (default 10).
        block_size: bits per block k, >= 2 (default 5, the classic trap5).
        reference_point: hypervolume reference point (default (1, 1), the worst values).
    """

    def __init__(
        self, n_blocks: int = 10, block_size: int = 5, reference_point: np.ndarray | None = None
    ) -> None:
        n_blocks = check_positive_int("DeceptiveTrap", "n_blocks", n_blocks, 1)
        block_size = check_positive_int("DeceptiveTrap", "block_size", block_size, 2)
        if block_size > 62:
            raise ValueError(f"DeceptiveTrap: block_size must be <= 62; got {block_size!r}")
        self.layout = GenomeLayout(n_genes=n_blocks, bits=block_size)
        self.objective_names = ("trap", "inverse_trap")
        self._set_reference_point(reference_point, (1.0, 1.0))

    def unitation(self, genes: np.ndarray) -> np.ndarray:
        """Ones per block on the chromosome (the Gray code of each gene), ``(B, n_blocks)``."""
        g = self.check_genes(genes)
        return np.bitwise_count(g ^ (g >> 1)).astype(np.int64)

    def objectives_from_genes(self, genes: np.ndarray) -> np.ndarray:
        u = np.bitwise_count(genes ^ (genes >> 1)).astype(np.int64)
        k = self.layout.bits
        total = float(self.layout.n_genes * k)
        f1 = 1.0 - trap(u, k).sum(axis=1) / total
        f2 = 1.0 - trap(k - u, k).sum(axis=1) / total
        return np.column_stack([f1, f2])

    def true_front(self, n: int) -> np.ndarray:
        """Points of the front: ``j = round(linspace(0, B, n))`` all-ones blocks.

        ``n = B + 1`` gives each of the ``B + 1`` Pareto-optimal objective vectors once; a
        larger ``n`` repeats some, a smaller one skips some.
        """
        n = check_positive_int("DeceptiveTrap", "n", n, 1)
        b = self.layout.n_genes
        a = 1.0 / (b * self.layout.bits)
        j = np.round(np.linspace(0.0, b, n))
        return np.column_stack([(b - j) * a, j * a])

    def exact_hypervolume(self) -> float:
        """Hypervolume of the whole front for the reference point (1, 1): ``1 - a^2 B (B+1) / 2``."""
        if not np.array_equal(self.reference_point, [1.0, 1.0]):
            raise ValueError(
                "DeceptiveTrap.exact_hypervolume is defined for reference_point (1, 1); got "
                f"{self.reference_point.tolist()}"
            )
        b = self.layout.n_genes
        a = 1.0 / (b * self.layout.bits)
        return 1.0 - a * a * b * (b + 1) / 2.0
