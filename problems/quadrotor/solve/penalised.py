"""The augmented least-squares system ``[A(b); w L] c = [y; 0]`` of a regularised fit.

The system the regularised consequent fit solves (by QR, :func:`~.linear.solve_linear`, or by
the normal equations, :func:`~.normal_equations.solve_penalised`) and the refinement projects
(:class:`~.projection.Projection`): beside its solvers, so they need nothing from the
evaluations that build it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from problems.quadrotor.solve.regularisation import augmented_weight
from problems.quadrotor.solve.training import TrainingData

__all__ = ["PenalisedSystem"]


class PenalisedSystem:
    """The augmented least-squares system ``[A(b); w L] c = [y; 0]`` of a training set.

    It offers what :class:`~problems.quadrotor.solve.projection.Projection` needs (``matrix``,
    ``derivatives``, ``y``, ``group_sizes``); with ``w = 0`` or an empty
    ``L`` it is the training set's own system.

    Args:
        data: the (fit) training set.
        penalty: ``(R, P)`` the rows ``w L``.
        penalty_gram: ``(P, P)`` their ``w^2 L^T L``, if known (else computed here).

    Attributes:
        penalty_gram: ``W^T W`` of the penalty rows ``W`` (for the normal equations).
    """

    def __init__(
        self, data: TrainingData, penalty: np.ndarray, penalty_gram: np.ndarray | None = None
    ) -> None:
        self.data = data
        self.penalty = np.asarray(penalty, dtype=np.float64)
        self.penalty_gram = self.penalty.T @ self.penalty if penalty_gram is None else penalty_gram
        self.y = np.concatenate([data.y, np.zeros(self.penalty.shape[0])])
        self.group_sizes = data.group_sizes

    @classmethod
    def at_strength(
        cls,
        data: TrainingData,
        L: np.ndarray,
        A: np.ndarray,
        lam: float,
        S: np.ndarray | None = None,
    ) -> PenalisedSystem:
        """The system of ``data`` with penalty ``L`` (``S = L^T L`` if known) at dimensionless
        strength ``lam`` (0: none), weighted for its regression matrix ``A``
        (:func:`~.regularisation.augmented_weight`)."""
        w = augmented_weight(A, lam) if lam > 0 else 0.0
        if not w > 0:
            return cls(data, L[:0])
        return cls(data, w * L, None if S is None else (w * w) * S)

    def augment(self, A: np.ndarray) -> np.ndarray:
        """``[A; w L]``, Fortran-ordered (``A`` itself without penalty rows)."""
        if not self.penalty.shape[0]:
            return A
        return np.asfortranarray(np.vstack([A, self.penalty]))

    def matrix(self, bs: Sequence[np.ndarray]) -> np.ndarray:
        """``(3N + R, P)`` Fortran-ordered augmented matrix."""
        return self.augment(self.data.matrix(bs))

    def derivatives(self, bs: Sequence[np.ndarray]) -> _PenalisedDerivatives:
        """Breakpoint derivatives of the augmented matrix (the penalty rows are constant)."""
        return _PenalisedDerivatives(self.data.derivatives(bs), self.penalty.shape[0])


class _PenalisedDerivatives:
    def __init__(self, inner: Any, n_penalty: int) -> None:
        self.inner = inner
        self.n_penalty = n_penalty

    def dA_c(self, c: np.ndarray) -> np.ndarray:
        top = self.inner.dA_c(c)
        return np.vstack([top, np.zeros((self.n_penalty, top.shape[1]))])

    def dAT_r(self, r: np.ndarray) -> np.ndarray:
        return self.inner.dAT_r(r[: r.shape[0] - self.n_penalty])
