"""The serial backend: evaluate in the calling process (the reference for every other backend).

Every batch is one call to ``problem.evaluate`` with the BLAS threads pinned exactly as in the
process and Ray workers (:func:`evo.backends.base.pinned_blas_threads`), so the other backends
are tested for bit-identity against this one.
"""

from __future__ import annotations

import numpy as np

from evo.backends.base import check_genes, evaluate_pinned
from evo.problem import EvaluationResult, Problem

__all__ = ["SerialBackend"]


class SerialBackend:
    """Evaluate every batch in this process, in one call to ``problem.evaluate``.

    Args:
        workers: accepted for a uniform signature; must be 1 (or None).
        fail_fast: raise :class:`~evo.backends.base.EvaluationError` on the first evaluation
            that raises instead of recording it as failed.
    """

    name = "serial"

    def __init__(self, workers: int | None = 1, fail_fast: bool = False) -> None:
        if workers not in (None, 1):
            raise ValueError(
                f"The 'workers' parameter of the serial backend must be 1; got {workers!r}. "
                "Use the 'process' or 'ray' backend for parallel evaluation."
            )
        self.workers = 1
        self.fail_fast = bool(fail_fast)
        self._problem: Problem | None = None

    def start(self, problem: Problem) -> None:
        """Remember ``problem`` for the following :meth:`evaluate` calls."""
        self._problem = problem

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate ``genes`` ``(B, n_genes)``; returns B results in the same order."""
        if self._problem is None:
            raise RuntimeError("SerialBackend.evaluate called before start(problem)")
        return evaluate_pinned(self._problem, check_genes(genes, self.name), self.fail_fast)

    def close(self) -> None:
        """Forget the problem; the backend may be started again."""
        self._problem = None

    def __enter__(self) -> SerialBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"SerialBackend(fail_fast={self.fail_fast})"
