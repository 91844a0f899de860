"""The evaluation cache: every distinct chromosome is evaluated once per run.

Chromosomes are keyed by their packed bits (``numpy.packbits`` of a row, 1 bit per locus); the
cache keeps, per key, the objectives ``(M,)``, the constraint violation (0 when the problem has
no constraints) and the refined genes ``(n_genes,)`` a problem may return (or none). Rows live in growing arrays, so a lookup of a batch is one dictionary pass
over its keys plus one fancy index, and the whole cache converts to and from plain arrays for
checkpoints (:meth:`EvaluationCache.to_arrays`, :meth:`EvaluationCache.from_arrays`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["EvaluationCache"]


class EvaluationCache:
    """Objectives and refined genes of every chromosome evaluated so far.

    Args:
        length: bits per chromosome L.
        n_genes: genes per chromosome.
        n_objectives: M.
    """

    def __init__(self, length: int, n_genes: int, n_objectives: int) -> None:
        self.length = int(length)
        self.n_genes = int(n_genes)
        self.n_objectives = int(n_objectives)
        self._rows: dict[bytes, int] = {}
        self._objectives = np.zeros((0, self.n_objectives))
        self._violations = np.zeros(0)
        self._genes = np.zeros((0, self.n_genes), dtype=np.int64)
        self._has_genes = np.zeros(0, dtype=bool)
        self._size = 0

    def __len__(self) -> int:
        return self._size

    @staticmethod
    def keys(genomes: np.ndarray) -> list[bytes]:
        """One key per chromosome of ``(B, L)`` 0/1 genomes (its packed bits)."""
        packed = np.packbits(np.asarray(genomes, dtype=np.uint8), axis=1)
        return [row.tobytes() for row in packed]

    def missing(self, keys: list[bytes]) -> np.ndarray:
        """Positions of the keys not yet cached, the first occurrence of each distinct one.

        Returns:
            int64 ``(K,)`` positions into ``keys``, in increasing order.
        """
        rows = self._rows
        seen: set[bytes] = set()
        out = []
        for i, k in enumerate(keys):  # a dictionary pass over one generation's keys
            if k not in rows and k not in seen:
                seen.add(k)
                out.append(i)
        return np.asarray(out, dtype=np.int64)

    def store(
        self,
        keys: list[bytes],
        objectives: np.ndarray,
        genes: np.ndarray | None,
        violations: np.ndarray | None = None,
    ) -> None:
        """Add new entries: ``keys`` (K,), objectives ``(K, M)``, refined genes ``(K, n_genes)`` or
        None, constraint violations ``(K,)`` or None (feasible)."""
        k = len(keys)
        if k == 0:
            return
        self._reserve(self._size + k)
        rows = np.arange(self._size, self._size + k)
        self._objectives[rows] = objectives
        self._violations[rows] = 0.0 if violations is None else violations
        if genes is not None:
            self._genes[rows] = genes
            self._has_genes[rows] = True
        for key, row in zip(keys, rows.tolist(), strict=True):
            self._rows[key] = row
        self._size += k

    def lookup(self, keys: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cached values of ``keys`` (every key must be cached).

        Returns:
            ``(objectives (B, M), refined genes (B, n_genes), has_refined (B,) bool)``.
        """
        rows = np.fromiter((self._rows[k] for k in keys), dtype=np.int64, count=len(keys))
        return self._objectives[rows], self._genes[rows], self._has_genes[rows]

    def lookup_violations(self, keys: list[bytes]) -> np.ndarray:
        """Cached constraint violations ``(B,)`` of ``keys`` (every key must be cached)."""
        rows = np.fromiter((self._rows[k] for k in keys), dtype=np.int64, count=len(keys))
        return self._violations[rows]

    def _reserve(self, size: int) -> None:
        capacity = self._objectives.shape[0]
        if size <= capacity:
            return
        new = max(size, 2 * capacity, 64)
        grow = new - capacity
        self._objectives = np.concatenate([self._objectives, np.zeros((grow, self.n_objectives))])
        self._violations = np.concatenate([self._violations, np.zeros(grow)])
        self._genes = np.concatenate([self._genes, np.zeros((grow, self.n_genes), dtype=np.int64)])
        self._has_genes = np.concatenate([self._has_genes, np.zeros(grow, dtype=bool)])

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The cache as arrays: ``cache_keys (K, ceil(L/8)) uint8``, ``cache_objectives (K, M)``,
        ``cache_genes (K, n_genes)``, ``cache_has_genes (K,)``, ``cache_violations (K,)``, in
        insertion order."""
        n_bytes = (self.length + 7) // 8
        keys = b"".join(self._rows)  # dicts keep insertion order, which is the row order
        return {
            "cache_keys": np.frombuffer(keys, dtype=np.uint8).reshape(self._size, n_bytes),
            "cache_objectives": self._objectives[: self._size].copy(),
            "cache_genes": self._genes[: self._size].copy(),
            "cache_has_genes": self._has_genes[: self._size].copy(),
            "cache_violations": self._violations[: self._size].copy(),
        }

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, np.ndarray], length: int, n_genes: int, n_objectives: int
    ) -> EvaluationCache:
        """Rebuild a cache from :meth:`to_arrays` output (without ``cache_violations``, as
        written before constraints existed, every entry is feasible)."""
        cache = cls(length, n_genes, n_objectives)
        keys = [row.tobytes() for row in np.asarray(arrays["cache_keys"], dtype=np.uint8)]
        cache._reserve(len(keys))
        k = len(keys)
        cache._objectives[:k] = arrays["cache_objectives"]
        cache._genes[:k] = arrays["cache_genes"]
        cache._has_genes[:k] = arrays["cache_has_genes"]
        if "cache_violations" in arrays:
            cache._violations[:k] = arrays["cache_violations"]
        cache._rows = {key: row for row, key in enumerate(keys)}
        cache._size = k
        return cache
