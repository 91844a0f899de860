"""Shared machinery of the benchmark problems: decoding, validation, hypervolume.

A benchmark problem here is an :class:`evo.problem.Problem` over ``n_genes`` Gray-coded integer
genes of ``bits`` bits. Continuous problems map gene ``v`` to the decision variable
``x = v / (2**bits - 1)`` in ``[0, 1]`` (so 0 and 1 are both reachable). Each problem knows a
``reference_point`` for the hypervolume, can sample its Pareto front (``true_front(n)``) and
computes hypervolumes with :func:`moocore.hypervolume`.
"""

from __future__ import annotations

import numpy as np

from evo.history import hypervolume
from evo.messages import shown
from evo.problem import EvaluationResult, GenomeLayout

__all__ = ["BenchmarkProblem", "check_positive_int"]


def check_positive_int(owner: str, name: str, value: int, minimum: int = 1) -> int:
    """``value`` as an int, or a ValueError naming ``owner.name`` when it is not an int >= minimum."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{owner}: {name} must be an integer >= {minimum}; got {shown(value)}")
    return int(value)


class BenchmarkProblem:
    """Base class: genome layout, objective names, reference point, decoding, hypervolume.

    Subclasses set ``layout``, ``objective_names`` and ``reference_point`` in ``__init__`` and
    implement :meth:`objectives_from_genes` and :meth:`true_front`.
    """

    layout: GenomeLayout
    objective_names: tuple[str, ...]
    reference_point: np.ndarray

    def _set_reference_point(self, reference_point, default) -> None:
        m = len(self.objective_names)
        ref = np.array(default if reference_point is None else reference_point, dtype=np.float64)
        if ref.shape != (m,) or not np.all(np.isfinite(ref)):
            raise ValueError(
                f"{type(self).__name__}: reference_point must be {m} finite floats; got "
                f"{shown(reference_point)}"
            )
        ref.flags.writeable = False
        self.reference_point = ref

    @property
    def n_objectives(self) -> int:
        """Number of objectives M."""
        return len(self.objective_names)

    def check_genes(self, genes: np.ndarray) -> np.ndarray:
        """``genes`` as int64 ``(B, n_genes)``, or a ValueError naming the shape or the range."""
        g = np.asarray(genes)
        n_genes, top = self.layout.n_genes, self.layout.max_value
        if g.ndim != 2 or g.shape[1] != n_genes:
            raise ValueError(
                f"{type(self).__name__}.evaluate: genes must have shape (batch_size, {n_genes}); "
                f"got shape {g.shape}"
            )
        if g.dtype == bool or not np.issubdtype(g.dtype, np.integer):
            raise ValueError(
                f"{type(self).__name__}.evaluate: genes must be an integer array; got dtype {g.dtype}"
            )
        if g.size and (g.min() < 0 or g.max() > top):
            raise ValueError(
                f"{type(self).__name__}.evaluate: genes must lie in [0, {top}]; got values in "
                f"[{g.min()}, {g.max()}]"
            )
        return g.astype(np.int64, copy=False)

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """Decision variables ``x = genes / (2**bits - 1)`` in ``[0, 1]``, shape ``(B, n_genes)``."""
        return self.check_genes(genes) / float(self.layout.max_value)

    def objectives_from_genes(self, genes: np.ndarray) -> np.ndarray:
        """Objective values ``(B, M)`` of validated int64 genes ``(B, n_genes)``."""
        raise NotImplementedError

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate a batch of integer genes ``(B, n_genes)``; objectives ``(B, M)``, minimised."""
        return EvaluationResult(objectives=self.objectives_from_genes(self.check_genes(genes)))

    def true_front(self, n: int) -> np.ndarray:
        """``n`` points ``(n, M)`` of the Pareto front (deterministic)."""
        raise NotImplementedError

    def hypervolume(self, front: np.ndarray) -> float:
        """Hypervolume of ``front`` ``(n, M)`` w.r.t. :attr:`reference_point` (moocore).

        Rows with NaN (failed evaluations) are ignored, and so are points that do not strictly
        dominate the reference point; an empty set has hypervolume 0, and a dominating point
        with a ``-inf`` objective gives ``inf`` (moocore itself would crash on it).
        """
        f = np.asarray(front, dtype=np.float64)
        m = self.n_objectives
        if f.ndim != 2 or f.shape[1] != m:
            raise ValueError(
                f"{type(self).__name__}.hypervolume: front must have shape (n_points, {m}); "
                f"got shape {f.shape}"
            )
        return hypervolume(f, self.reference_point)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(n_genes={self.layout.n_genes}, bits={self.layout.bits}, "
            f"reference_point={self.reference_point.tolist()})"
        )
