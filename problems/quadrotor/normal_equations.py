"""The regularised linear step by the normal equations: the generalising evaluation's fast path.

The generalising evaluation (:mod:`problems.quadrotor.generalising`) fits the consequents of the
augmented system ``[A; w L] c = [y; 0]`` by Householder QR, about ``2 M P^2`` flops for ``M``
rows and ``P`` columns, five times per evaluation (start, three refinement points, the rounded
genes). The regularisation bounds the condition number of the augmented matrix (``log10 cond``
2-5 on the identification cases), so the normal equations::

    G c = A^T y,        G = A^T A + w^2 L^T L,

give ``c`` to a relative accuracy of about ``eps cond(G)`` for a ninth of the cost (one
``A^T A``, ``M P^2`` flops at BLAS-3 speed, and a Cholesky factorisation of the small ``G``).
:class:`NormalSolution` refuses (raises :class:`numpy.linalg.LinAlgError`) when ``G`` is not
positive definite or its estimated condition number exceeds ``10 ** (2 * LOG10_COND_LIMIT)``,
so the caller falls back to the QR path exactly where the normal equations lose accuracy; the
paper's unregularised, rank-deficient systems always take the QR path.

:class:`NormalSolution` has the interface of :class:`~problems.quadrotor.linear.LinearSolution`
that :class:`~problems.quadrotor.projection.Projection` uses, in the identity frame. Kaufman's
variable-projection Jacobian of the augmented residual is formed explicitly::

    E = G^-1 A^T D,      J = [-(D - A E); w L E],      D = (dA/db_k) c  (M, nb),

(and the Golub-Pereyra term ``-[A; w L] G^-1 (dA/db_k)^T r`` when asked), ``M P nb`` flops
instead of two applications of ``Q``.

:func:`~problems.quadrotor.generalising.evaluate_generalising` uses this linear step by default
(``linear="normal"``, with the QR fallback), and the cross-validation's fold fits from per-piece
Gram matrices (:class:`FoldPieces`, :func:`choose_lambda_cv_normal`). Measured (one BLAS thread,
CPU time): 1.2-1.4 times faster on the 301-401-sample identification cases, 2.3 times on 3,001
samples; hold-out errors equal to 1e-10 relative, log10 condition numbers to 1e-4 (eigenvalues of
``G`` instead of singular values), the same strengths and refined genes on 20 chromosomes x 4
data sets (tests/problems/quadrotor/test_normal_equations.py checks against brute-force lstsq).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from problems.quadrotor.linear import LOG10_COND_SINGULAR, solve_linear

if TYPE_CHECKING:  # annotations only: generalising builds on this module
    from problems.quadrotor.generalising import PenalisedSystem, SplitData

__all__ = [
    "LOG10_COND_LIMIT",
    "NormalSolution",
    "solve_penalised",
    "FoldPieces",
    "choose_lambda_cv_normal",
    "fold_plan",
]

#: The normal equations are used while ``log10 cond([A; w L])`` stays below this (so that
#: ``cond(G) <= 1e10`` and ``c`` keeps about 6 significant digits); beyond, the QR path.
LOG10_COND_LIMIT = 5.0


def _cholesky(G: np.ndarray) -> np.ndarray | None:
    """The upper Cholesky factor of ``G`` (LAPACK ``potrf``), or None if not positive definite."""
    factor, info = scipy.linalg.lapack.dpotrf(G, lower=0, clean=0)
    return factor if info == 0 else None


def _cho_solve(factor: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``G^-1 b`` from the factor of :func:`_cholesky` (LAPACK ``potrs``)."""
    x, info = scipy.linalg.lapack.dpotrs(factor, b, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
    return x


class NormalSolution:
    """``min ||A c - y||^2 + ||W c||^2`` by the normal equations (Cholesky of ``G``).

    Args:
        A: ``(M, P)`` finite regression matrix.
        y: ``(M,)`` right-hand side.
        penalty: ``(R, P)`` penalty rows ``W = w L`` (``R = 0``: plain least squares).
        exact: compute the condition number from the eigenvalues of ``G`` (for the
            objective); otherwise only the cheap LAPACK estimate that guards the accuracy.
        gram: ``A^T A`` if already computed (it is not modified).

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
    ) -> None:
        self.A, self.penalty = A, penalty
        G = A.T @ A if gram is None else gram.copy()
        if penalty.shape[0]:
            G += penalty.T @ penalty
        anorm = float(np.abs(G).sum(axis=0).max())
        factor = _cholesky(G)
        if factor is None:
            raise np.linalg.LinAlgError("the normal matrix is not positive definite")
        self._factor = factor
        rcond, info = scipy.linalg.lapack.dpocon(factor, anorm)
        if info != 0 or not rcond > 10.0 ** (-2 * LOG10_COND_LIMIT):
            raise np.linalg.LinAlgError(
                f"the normal matrix is too ill-conditioned (1-norm rcond {rcond:.1e})"
            )
        self.c = _cho_solve(factor, A.T @ y)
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
        E = _cho_solve(self._factor, rhs)
        top = self.A @ E
        top -= D
        return np.vstack([top, self.penalty @ E])

    rotated_jacobian = projected_jacobian


def solve_penalised(
    A: np.ndarray, system: PenalisedSystem, exact: bool = True, gram: np.ndarray | None = None
):
    """The fit of ``system`` at its matrix ``A``: :class:`NormalSolution`, or the QR solution of
    the augmented matrix (:func:`~problems.quadrotor.linear.solve_linear`) where the normal
    equations refuse (both have ``c``, ``residual`` (augmented), ``rank`` and ``log10_cond``)."""
    try:
        return NormalSolution(A, system.data.y, system.penalty, exact, gram)
    except np.linalg.LinAlgError:
        return solve_linear(
            system.augment(A), system.y, exact=exact, overwrite_a=True, blocked=True
        )


class FoldPieces:
    """The rows of cross-validation folds grouped into pieces that every fold treats alike.

    Two rows are in the same piece when, for every fold, both or neither are held out and both
    or neither are excluded from its fit. Each fold's held-out and excluded rows are then unions
    of pieces, so its fit Gram matrix is the total one less its excluded pieces': one pass over
    the rows (per-piece ``A_p^T A_p``, in total one ``A^T A``) serves every fold and the fit.
    Time-blocked folds make the pieces a few contiguous runs of rows (blocks and guard strips,
    per torque component), which are used as views of ``A``, never copied.

    Args:
        folds: per fold ``(held, excluded)`` row indices (as
            :attr:`~problems.quadrotor.generalising.SplitData.folds`).
        n_rows: ``M``.

    Attributes:
        runs: ``(n_runs, 3)`` ``start, stop, piece`` of the maximal runs of consecutive rows
            of one piece, in row order.
        n_pieces: number of pieces.
        excluded, held: per fold, the indices of its excluded pieces and of its held runs.
        excluded_rows: per fold, the number of rows excluded from its fit.
    """

    def __init__(self, folds: Sequence[tuple[np.ndarray, np.ndarray]], n_rows: int) -> None:
        signature = np.zeros((n_rows, 2 * len(folds)), dtype=bool)
        for k, (held, excluded) in enumerate(folds):
            signature[held, 2 * k] = True
            signature[excluded, 2 * k + 1] = True
        kinds, piece = np.unique(signature, axis=0, return_inverse=True)
        piece = piece.reshape(-1)
        starts = np.flatnonzero(np.diff(piece, prepend=-1) != 0)
        stops = np.append(starts[1:], n_rows)
        self.runs = np.column_stack([starts, stops, piece[starts]])
        self.n_pieces = kinds.shape[0]
        held_pieces = [np.flatnonzero(kinds[:, 2 * k]) for k in range(len(folds))]
        self.held = [np.flatnonzero(np.isin(self.runs[:, 2], h)) for h in held_pieces]
        self.excluded = [np.flatnonzero(kinds[:, 2 * k + 1]) for k in range(len(folds))]
        self.excluded_rows = [int(np.asarray(e).size) for _, e in folds]
        self.n_rows = n_rows


def choose_lambda_cv_normal(
    A: np.ndarray,
    y: np.ndarray,
    S: np.ndarray,
    lambdas: Sequence[float],
    pieces: FoldPieces,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~problems.quadrotor.regularisation.choose_lambda_cv` from per-piece Gram matrices.

    Args:
        A, y: all the training rows, ``(M, P)`` and ``(M,)``.
        S: ``(P, P)`` ``L^T L`` of the penalty.
        lambdas: candidate dimensionless strengths.
        pieces: the folds' pieces of the rows of ``A``.

    Returns:
        ``(lambda, scores, residual, gram)``: as ``choose_lambda_cv`` (the chosen strength, the
        mean squared held-out residual per candidate, the held-out residuals ``A c_fold - y`` of
        every row at the chosen strength), and ``A^T A``.
    """
    M, P = A.shape
    grams = np.zeros((pieces.n_pieces, P, P))
    rhs = np.zeros((pieces.n_pieces, P))
    for start, stop, p in pieces.runs:
        block = A[start:stop]  # a view
        grams[p] += block.T @ block
        rhs[p] += y[start:stop] @ block
    G, g = grams.sum(axis=0), rhs.sum(axis=0)
    s = float(np.trace(G)) / (M * P)  # the mean squared entry of A (column_scale)
    n_lam = len(lambdas)
    residuals = np.zeros((n_lam, M))
    scores = np.zeros(n_lam)
    for held, excluded, n_excluded in zip(
        pieces.held, pieces.excluded, pieces.excluded_rows, strict=True
    ):
        Nk = G - grams[excluded].sum(axis=0)
        bk = g - rhs[excluded].sum(axis=0)
        base = (M - n_excluded) * s
        C = np.zeros((P, n_lam))
        for i, lam in enumerate(lambdas):
            if not np.isfinite(scores[i]):
                continue
            factor = _cholesky(Nk + (base * lam) * S)
            if factor is None:
                scores[i] = np.inf
                continue
            C[:, i] = _cho_solve(factor, bk)
        for start, stop, _ in pieces.runs[held]:
            r = A[start:stop] @ C - y[start:stop, None]  # (rows, n_lam): every strength at once
            residuals[:, start:stop] = r.T
            scores += np.einsum("ij,ij->j", r, r)
    scores = np.where(np.isfinite(scores), scores / M, np.inf)
    if not np.any(np.isfinite(scores)):
        return float(lambdas[-1]), scores, residuals[-1], G
    best = int(np.argmin(scores))
    return float(lambdas[best]), scores, residuals[best], G


#: per split data set: its FoldPieces and L^T L (built on first use)
_PLANS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def fold_plan(data: SplitData) -> tuple[FoldPieces | None, np.ndarray]:
    """The cross-validation pieces of ``data``'s folds (None without folds) and ``L^T L``,
    built once per split data set."""
    if data not in _PLANS:
        pieces = None
        if data.folds is not None:
            pieces = FoldPieces(data.folds, 3 * data.fit.regression.n_samples)
        _PLANS[data] = (pieces, data.L.T @ data.L)
    return _PLANS[data]
