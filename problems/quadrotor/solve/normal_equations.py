"""The regularised linear step by the normal equations: the generalising evaluation's fast path.

The generalising evaluation (:mod:`problems.quadrotor.scoring.generalising`) fits the consequents of the
augmented system ``[A; w L] c = [y; 0]`` by Householder QR, about ``2 M P^2`` flops for ``M``
rows and ``P`` columns, five times per evaluation (start, three refinement points, the rounded
genes). The regularisation bounds the condition number of the augmented matrix (``log10 cond``
2-5 on the identification cases), so the normal equations::

    G c = A^T y,        G = A^T A + w^2 L^T L,

give ``c`` to a relative accuracy of about ``eps cond(G)`` for a ninth of the cost (one
``A^T A``, ``M P^2`` flops at BLAS-3 speed, and a Cholesky factorisation of the small ``G``).
:class:`NormalSolution` refuses (raises :class:`numpy.linalg.LinAlgError`) when ``G`` is not
positive definite or its estimated condition number exceeds ``10 ** (2 * LOG10_COND_LIMIT)``,
so the caller falls back to the QR path where the normal equations would lose the residual's
accuracy; the paper's unregularised, rank-deficient systems always take the QR path.

:class:`NormalSolution` has the interface of :class:`~problems.quadrotor.solve.linear.LinearSolution`
that :class:`~problems.quadrotor.solve.projection.Projection` uses, in the identity frame. Kaufman's
variable-projection Jacobian of the augmented residual is formed explicitly::

    E = G^-1 A^T D,      J = [-(D - A E); w L E],      D = (dA/db_k) c  (M, nb),

(and the Golub-Pereyra term ``-[A; w L] G^-1 (dA/db_k)^T r`` when asked), ``M P nb`` flops
instead of two applications of ``Q``.

:func:`~problems.quadrotor.scoring.generalising.evaluate_generalising` uses this linear step by default
(``linear="normal"``, with the QR fallback); the cross-validation's fold fits are normal
equations with either linear step (:func:`~problems.quadrotor.solve.regularisation.choose_lambda_cv`).
Measured (one BLAS thread, CPU time, ``python -m benchmarks.bench_evaluation --dts 0.01``, rows
``gen-K`` and ``gen-K-qr``): 50 ms against 77 ms per evaluation on the paper's data;
tests/problems/quadrotor/test_normal_equations.py checks the objectives, strengths and refined
genes against the QR path and the fold fits against brute-force lstsq.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from problems.quadrotor.solve.linear import LOG10_COND_SINGULAR, solve_linear
from problems.quadrotor.solve.penalised import PenalisedSystem
from problems.quadrotor.solve.regularisation import cholesky_lower, cholesky_solve

__all__ = [
    "LOG10_COND_LIMIT",
    "NormalSolution",
    "solve_penalised",
]

#: The normal equations are used while ``log10 cond([A; w L])`` stays below this; beyond, the QR
#: path. At ``cond(A) = 1e7`` the solution ``c`` keeps only about two digits along the weakest
#: singular direction, but the residual ``y - A c``, the fold predictions and the Jacobian, which
#: are all the evaluation uses of it, keep a relative accuracy of about ``eps cond(A)`` (1e-9):
#: on the paper's data (log10 cond 3.3-5.6) 29 of 30 random chromosomes get the QR path's
#: refined genes, the 30th a point 3e-5 away in held-out error. The final model is always
#: refitted by QR (:func:`~problems.quadrotor.scoring.generalising.refit_model`).
LOG10_COND_LIMIT = 7.0


class NormalSolution:
    """``min ||A c - y||^2 + ||W c||^2`` by the normal equations (Cholesky of ``G``).

    Args:
        A: ``(M, P)`` finite regression matrix.
        y: ``(M,)`` right-hand side.
        penalty: ``(R, P)`` penalty rows ``W = w L`` (``R = 0``: plain least squares).
        exact: compute the condition number from the eigenvalues of ``G`` (for the
            objective); otherwise only the cheap LAPACK estimate that guards the accuracy.
        gram: ``A^T A`` if already computed (it is not modified).
        penalty_gram: ``W^T W`` if already computed (it is not modified).

    Attributes:
        c: ``(P,)`` the solution.
        residual: ``(M + R,)`` ``[y - A c; -W c]``, the augmented residual.
        rank: ``P`` (the normal equations are only used at full rank).
        log10_cond: ``log10 cond([A; W])`` (NaN if not ``exact``).

    Raises:
        numpy.linalg.LinAlgError: if ``G`` is not positive definite or too ill-conditioned
            for the normal equations (see :data:`LOG10_COND_LIMIT`): use the QR path.
    """

    def __init__(
        self,
        A: np.ndarray,
        y: np.ndarray,
        penalty: np.ndarray,
        exact: bool = True,
        gram: np.ndarray | None = None,
        penalty_gram: np.ndarray | None = None,
    ) -> None:
        self.A, self.penalty = A, penalty
        G = A.T @ A if gram is None else gram.copy()
        if penalty.shape[0]:
            G += penalty.T @ penalty if penalty_gram is None else penalty_gram
        anorm = float(np.abs(G).sum(axis=0).max())
        factor = cholesky_lower(G.copy() if exact else G)
        if factor is None:
            raise np.linalg.LinAlgError("the normal matrix is not positive definite")
        self._factor = factor
        rcond, info = scipy.linalg.lapack.dpocon(factor, anorm, uplo="L")
        if info != 0 or not rcond > 10.0 ** (-2 * LOG10_COND_LIMIT):
            raise np.linalg.LinAlgError(
                f"the normal matrix is too ill-conditioned (1-norm rcond {rcond:.1e})"
            )
        self.c = cholesky_solve(factor, A.T @ y)
        self.residual = np.concatenate([y - A @ self.c, -(penalty @ self.c)])
        self.rank = A.shape[1]
        self.log10_cond = float("nan")
        if exact:
            ev = scipy.linalg.eigvalsh(G, lower=False, check_finite=False)
            self.log10_cond = (
                min(0.5 * (math.log10(ev[-1]) - math.log10(ev[0])), LOG10_COND_SINGULAR)
                if ev[0] > 0
                else LOG10_COND_SINGULAR
            )
            if self.log10_cond > LOG10_COND_LIMIT:
                raise np.linalg.LinAlgError(
                    f"the normal matrix is too ill-conditioned (log10 cond {self.log10_cond:.1f})"
                )

    @property
    def cost(self) -> float:
        """The squared norm of the augmented residual."""
        return float(self.residual @ self.residual)

    def rotated_residual(self) -> np.ndarray:
        """The augmented residual (the identity frame)."""
        return self.residual

    def projected_jacobian(self, dA_c: np.ndarray, dAT_r: np.ndarray | None = None) -> np.ndarray:
        """``-(I - P) [D; 0] - [A; W] G^-1 dAT_r`` (the second term skipped if None).

        Args:
            dA_c: ``(M, nb)`` or ``(M + R, nb)`` (zero penalty rows) columns ``(dA/db_k) c``.
            dAT_r: ``(P, nb)`` columns ``(dA/db_k)^T r`` (Golub-Pereyra), or None (Kaufman).

        Returns:
            ``(M + R, nb)`` Jacobian of :attr:`residual` with respect to the breakpoints.
        """
        M = self.A.shape[0]
        D = dA_c[:M]
        rhs = self.A.T @ D
        if dAT_r is not None:
            rhs = rhs - dAT_r  # the Golub-Pereyra term shares the solve: -[A; W] G^-1 dAT_r
        E = cholesky_solve(self._factor, rhs)
        top = self.A @ E
        top -= D
        return np.vstack([top, self.penalty @ E])

    rotated_jacobian = projected_jacobian


def solve_penalised(
    A: np.ndarray, system: PenalisedSystem, exact: bool = True, gram: np.ndarray | None = None
):
    """The fit of ``system`` at its matrix ``A``: :class:`NormalSolution`, or the QR solution of
    the augmented matrix (:func:`~problems.quadrotor.solve.linear.solve_linear`) where the normal
    equations refuse (both have ``c``, ``residual`` (augmented), ``rank`` and ``log10_cond``)."""
    try:
        return NormalSolution(A, system.data.y, system.penalty, exact, gram, system.penalty_gram)
    except np.linalg.LinAlgError:
        return solve_linear(
            system.augment(A), system.y, exact=exact, overwrite_a=True, blocked=True
        )
