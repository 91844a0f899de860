"""The gene codec of the fuzzy-genetic identification (Nemes 2016, section 6, step 1).

A chromosome is ``n_partitions x (K - 1)`` Gray-decoded 16-bit integers (24 for the paper's
K = 5), ``K - 1`` per partition in the order D13(theta), D22(phi), D23(phi), D23(theta),
D33(phi), D33(theta). Each partition's integers are its ``a`` of eq. 18
(:func:`problems.quadrotor.fuzzy.partitions.breakpoints`), which depend on ratios only, so
:func:`encode_groups` rescales a refined ``a`` to a maximum of 65535 before rounding.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from problems.quadrotor.fuzzy.partitions import check_memberships

__all__ = [
    "GENE_BITS",
    "GENE_MAX",
    "check_genes",
    "decode_genes",
    "encode_groups",
    "split_groups",
    "uniform_genes",
]

GENE_BITS = 16
GENE_MAX = (1 << GENE_BITS) - 1


def check_genes(genes: np.ndarray, n_genes: int | None = None) -> np.ndarray:
    """``genes`` as int64 ``(n_genes,)``; ValueError naming the shape, dtype or range otherwise.

    Args:
        genes: ``(n_genes,)`` integers (or integral floats) in [0, 65535].
        n_genes: the required length (any if None).
    """
    arr = np.asarray(genes)
    if arr.ndim != 1:
        raise ValueError(f"genes must have shape (n_genes,); got shape {arr.shape}")
    if n_genes is not None and arr.shape[0] != n_genes:
        raise ValueError(f"genes must have {n_genes} entries; got {arr.shape[0]}")
    if arr.dtype == bool or not (
        np.issubdtype(arr.dtype, np.integer)
        or (np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr)))
    ):
        raise ValueError(f"genes must be integers in [0, {GENE_MAX}]; got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.size and (arr.min() < 0 or arr.max() > GENE_MAX):
        raise ValueError(
            f"genes must be integers in [0, {GENE_MAX}]; got values in [{arr.min()}, {arr.max()}]"
        )
    return arr


def decode_genes(genes: np.ndarray, memberships: int = 5) -> list[np.ndarray]:
    """Split decoded integer genes into the ``a`` vector of each partition.

    Args:
        genes: ``(n_partitions * (K - 1),)`` integers in [0, 65535] (already Gray-decoded); the
            paper's 24 in the order D13(theta), D22(phi), D23(phi), D23(theta), D33(phi),
            D33(theta).
        memberships: K.

    Returns:
        ``n_partitions`` float arrays of shape ``(K - 1,)`` (may be all zero: see
        :func:`problems.quadrotor.fuzzy.partitions.breakpoints`).
    """
    per = check_memberships(memberships) - 1
    arr = check_genes(genes)
    if arr.shape[0] % per:
        raise ValueError(f"genes must hold a multiple of K - 1 = {per} values; got {arr.shape[0]}")
    return [g.astype(np.float64) for g in arr.reshape(-1, per)]


def split_groups(genes: np.ndarray, sizes: Sequence[int]) -> list[np.ndarray]:
    """Split a chromosome (or a refined ``x``) into its partitions' ``a`` vectors.

    Args:
        genes: ``(sum(sizes),)`` numbers.
        sizes: ``K_p - 1`` for each partition, in order.

    Returns:
        One float array of shape ``(sizes[p],)`` per partition.
    """
    arr = np.asarray(genes)
    if arr.shape != (sum(sizes),):
        raise ValueError(f"genes must have shape ({sum(sizes)},); got {arr.shape}")
    cuts = np.cumsum(sizes)[:-1]
    return [g.astype(np.float64) for g in np.split(arr, cuts)]


def encode_groups(groups: Sequence[np.ndarray]) -> np.ndarray:
    """Rescale each partition's ``a`` to a maximum of 65535 and round to integer genes.

    Args:
        groups: ``(K - 1,)`` non-negative arrays, each with a positive entry.

    Returns:
        ``(n_partitions * (K - 1),)`` int64 genes; ``b`` is unchanged up to rounding.
    """
    out = []
    for i, a in enumerate(groups):
        a = np.asarray(a, dtype=np.float64)
        if not np.all(np.isfinite(a)) or np.any(a < 0) or not np.any(a > 0):
            raise ValueError(
                f"group {i}: a must be finite, non-negative and not all zero; got {a.tolist()!r}"
            )
        out.append(np.rint(a / a.max() * GENE_MAX).astype(np.int64))
    return np.concatenate(out)


def uniform_genes(n_partitions: int = 6, memberships: int | Sequence[int] = 5) -> np.ndarray:
    """Genes of uniform partitions (all a equal, at the maximum).

    Args:
        n_partitions: number of partitions.
        memberships: K of every partition, or one K per partition.
    """
    if isinstance(memberships, int | np.integer):
        memberships = [int(memberships)] * n_partitions
    if len(memberships) != n_partitions:
        raise ValueError(
            f"memberships must hold one count per partition ({n_partitions}); "
            f"got {len(memberships)}"
        )
    n = sum(check_memberships(k) - 1 for k in memberships)
    return np.full(n, GENE_MAX, dtype=np.int64)
