"""The linear step of the identification: least squares ``A c = y`` (Nemes 2016, section 6, step 4).

``c = A^+ y`` by SVD least squares, minimum-norm where ``A`` is rank-deficient (singular values
below ``rcond * s_max`` are dropped; ``rcond`` defaults to ``eps * max(A.shape)``, as in
``numpy.linalg.lstsq``). The thin SVD is computed in two stages, which costs about one
``numpy.linalg.lstsq``:

1. :class:`HouseholderQR`: ``A = Q R`` by Householder QR, ``Q`` kept as reflectors and applied,
   never formed (LAPACK ``geqrf``, or with ``blocked=True`` the compact-WY ``geqrt``: 2-3 times
   faster on tall matrices, 9003 x 172 and taller, the same factorisation with other rounding);
2. the small ``P x P`` triangle ``R``: ``R = U_R S V^T`` (SVD; :class:`LinearSolution` with
   ``exact=True``), or a rank-revealing QR of ``R`` (``exact=False``: a basic solution with the
   same residual, enough for the projected residual and Kaufman's Jacobian).

:class:`LinearSolution` also provides the projected residual and the variable-projection
Jacobian (Golub-Pereyra, or Kaufman's approximation which drops the second term)::

    dr/db_k = -(I - A A^+) (dA/db_k) c  -  (A^+)^T (dA/db_k)^T r,

directly or in the frame of ``Q`` (:meth:`LinearSolution.rotated_residual`,
:meth:`LinearSolution.rotated_jacobian`: the same linear model, one application of ``Q`` fewer).

A regularised solver (ridge through the augmented system ``[A; sqrt(lam) I]``, truncated SVD)
belongs beside :class:`LinearSolution`: stage 1 is shared (``Q^T [A; sqrt(lam) I] =
[R; 0; sqrt(lam) I]``), only the factorisation of the small matrix differs.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

__all__ = [
    "LOG10_COND_SINGULAR",
    "HouseholderQR",
    "thin_svd",
    "LinearSolution",
    "solve_linear",
    "projected_jacobian",
    "JACOBIAN_METHODS",
]

#: log10 condition number reported when the smallest singular value is exactly zero.
LOG10_COND_SINGULAR = 400.0
#: the analytic variable-projection Jacobians.
JACOBIAN_METHODS = ("golub-pereyra", "kaufman")
#: block size of the compact-WY QR (``HouseholderQR(blocked=True)``).
QRT_BLOCK = 32


class HouseholderQR:
    """``A = Q R`` by Householder QR with ``Q`` kept as reflectors (LAPACK ``geqrf``/``ormqr``).

    Args:
        A: ``(M, P)`` finite matrix, ``M >= P``.
        overwrite_a: let the factorisation destroy ``A`` (saves a copy when ``A`` is
            Fortran-ordered).
        blocked: the compact-WY blocked QR (``geqrt``/``gemqrt``, block :data:`QRT_BLOCK`):
            about 1.5 times faster on the identification's tall matrices, with other rounding
            than ``geqrf`` (so the paper's minimum-norm solutions keep ``geqrf``).

    Attributes:
        R: ``(P, P)`` upper triangle.
        n_rows, n_columns: ``M`` and ``P``.
    """

    def __init__(self, A: np.ndarray, overwrite_a: bool = False, blocked: bool = False) -> None:
        if not np.all(np.isfinite(A)):
            raise ValueError("the regression matrix A has non-finite entries")
        M, P = A.shape
        if M < P:
            raise ValueError(f"A must have at least as many rows as columns; got shape {A.shape}")
        self.blocked = blocked
        if blocked:
            self._qr, self._t, info = scipy.linalg.lapack.dgeqrt(
                min(QRT_BLOCK, P), A, overwrite_a=overwrite_a
            )
            if info != 0:
                raise np.linalg.LinAlgError(f"dgeqrt failed (info={info})")
        else:
            (self._qr, self._tau), _ = scipy.linalg.qr(
                A, mode="raw", check_finite=False, overwrite_a=overwrite_a
            )
        self.n_rows, self.n_columns = M, P
        self.R = np.triu(self._qr[:P, :P])

    def _apply(self, X: np.ndarray, trans: str) -> np.ndarray:
        if self.blocked:
            out, info = scipy.linalg.lapack.dgemqrt(self._qr, self._t, X, "L", trans)
            name = "dgemqrt"
        else:
            out, _, info = scipy.linalg.lapack.dormqr(
                "L", trans, self._qr, self._tau, X, lwork=max(1, 64 * X.shape[1])
            )
            name = "dormqr"
        if info != 0:
            raise np.linalg.LinAlgError(f"{name} failed (info={info})")
        return out

    def apply_qt(self, X: np.ndarray) -> np.ndarray:
        """``Q^T X`` (full ``M x M`` ``Q``) for ``X`` ``(M, n)``."""
        return self._apply(X, "T")

    def apply_q(self, top: np.ndarray) -> np.ndarray:
        """``Q [top; 0]`` ``(M, n)`` for ``top`` ``(P, n)``."""
        X = np.zeros((self.n_rows, top.shape[1]), order="F")
        X[: self.n_columns] = top
        return self._apply(X, "N")


def thin_svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD ``(U, s, Vt)`` by ``gesdd``, falling back to ``gesvd`` if it does not converge."""
    try:
        return scipy.linalg.svd(A, full_matrices=False, check_finite=False, lapack_driver="gesdd")
    except np.linalg.LinAlgError:
        # gesdd occasionally fails to converge where the slower QR-iteration driver succeeds
        return scipy.linalg.svd(A, full_matrices=False, check_finite=False, lapack_driver="gesvd")


class LinearSolution:
    """Minimum-norm least-squares solution of ``A c = y`` through ``A = Q R``, ``R = U_R S V^T``.

    ``A`` is factored by :class:`HouseholderQR` and ``R`` by the SVD, so ``A = (Q U_R) S V^T``
    is the thin SVD of ``A``. Singular values below ``rcond * s_max`` are dropped (rank).
    Arguments as in :func:`solve_linear`.

    Attributes:
        c: ``(P,)`` minimum-norm solution (a basic one if not ``exact``).
        residual: ``(M,)`` ``y - A c``.
        s: ``(P,)`` all singular values of ``A``, descending (``|diag|`` of the pivoted QR of
            ``R`` if not ``exact``).
        rank: numerical rank.
        log10_cond: ``log10(s_max / s_min)`` (:data:`LOG10_COND_SINGULAR` if ``s_min = 0``;
            NaN if not ``exact``).
        exact: whether the SVD was used.
    """

    def __init__(
        self,
        A: np.ndarray,
        y: np.ndarray,
        rcond: float | None = None,
        exact: bool = True,
        overwrite_a: bool = False,
        blocked: bool = False,
    ) -> None:
        self.qr = HouseholderQR(A, overwrite_a, blocked)
        M, P = A.shape
        R = self.qr.R
        if rcond is None:
            rcond = np.finfo(np.float64).eps * max(M, P)
        self._P = P
        self.exact = exact
        if exact:
            Ur, s, Vt = thin_svd(R)
            if not s.size or not s[0] > 0:
                raise ValueError("the regression matrix A is zero")
            rank = int(np.count_nonzero(s > rcond * s[0]))
            # orthonormal range basis of R (rank columns), and the SVD factors that span it
            self._Ur, self._sr, self._Vr = Ur[:, :rank], s[:rank], Vt[:rank]
            self._z = self.qr.apply_qt(y[:, None])[:, 0]  # Q^T y, (M,)
            top = self._z[:P]
            c = self._Vr.T @ ((self._Ur.T @ top) / self._sr)
            smin = s[-1]
            self.log10_cond = (
                min(float(math.log10(s[0]) - math.log10(smin)), LOG10_COND_SINGULAR)
                if smin > 0
                else LOG10_COND_SINGULAR
            )
        else:
            # rank-revealing QR of the small R: range basis and a basic (not minimum-norm)
            # solution, enough for the projected residual and Kaufman's Jacobian
            Q2, R2, piv = scipy.linalg.qr(R, pivoting=True, check_finite=False)
            d = np.abs(np.diag(R2))
            if not d.size or not d[0] > 0:
                raise ValueError("the regression matrix A is zero")
            rank = int(np.count_nonzero(d > rcond * d[0]))
            self._Ur, self._sr, self._Vr = Q2[:, :rank], None, None
            self._z = self.qr.apply_qt(y[:, None])[:, 0]
            top = self._z[:P]
            z = scipy.linalg.solve_triangular(
                R2[:rank, :rank], Q2[:, :rank].T @ top, check_finite=False
            )
            c = np.zeros(P)
            c[piv[:rank]] = z
            s = d
            self.log10_cond = float("nan")
        self.s = s
        self.rank = rank
        self.c = c
        self._Rc = R @ c
        self._y = y
        self._residual: np.ndarray | None = None

    @property
    def residual(self) -> np.ndarray:
        """``(M,)`` ``y - A c`` (computed on first use: the rotated frame does without it)."""
        if self._residual is None:
            # A c = Q [R c; 0]: A itself may have been overwritten by the factorisation
            self._residual = self._y - self.qr.apply_q(self._Rc[:, None])[:, 0]
        return self._residual

    @property
    def cost(self) -> float:
        """The squared residual norm ``r @ r``."""
        return float(self.residual @ self.residual)

    def rotated_residual(self) -> np.ndarray:
        """``Q^T (y - A c)`` (full ``Q`` of the QR of A), ``(M,)``: same norm as the residual."""
        r = self._z.copy()
        r[: self._P] -= self._Rc
        return r

    def _check_golub_pereyra(self, dAT_r: np.ndarray | None) -> None:
        if dAT_r is not None and not self.exact:
            raise ValueError("the Golub-Pereyra term needs an exact (SVD) solution")

    def rotated_jacobian(self, dA_c: np.ndarray, dAT_r: np.ndarray | None = None) -> np.ndarray:
        """``Q^T`` times :meth:`projected_jacobian`: one application of ``Q`` instead of two.

        Paired with :meth:`rotated_residual` at the same point this is the same linear model
        (``Q`` is orthogonal), so a trust-region step computed from it is the same.
        """
        self._check_golub_pereyra(dAT_r)
        J = -self.qr.apply_qt(np.asfortranarray(dA_c))
        W = J[: self._P]  # -(Q^T dA_c) top rows
        T = self._Ur @ (self._Ur.T @ W)
        if dAT_r is not None:
            T += self._Ur @ ((self._Vr @ dAT_r) / self._sr[:, None])
        J[: self._P] -= T
        return J

    def range_basis(self) -> np.ndarray:
        """``U`` ``(M, rank)``: orthonormal basis of the numerical range of ``A``."""
        return self.qr.apply_q(self._Ur)

    def projected_jacobian(self, dA_c: np.ndarray, dAT_r: np.ndarray | None = None) -> np.ndarray:
        """``-(I - U U^T) dA_c - U S^-1 V^T dAT_r`` (the second term skipped if None)."""
        self._check_golub_pereyra(dAT_r)
        W = self.qr.apply_qt(np.asfortranarray(dA_c))[: self._P]
        T = self._Ur @ (self._Ur.T @ W)
        if dAT_r is not None:
            T -= self._Ur @ ((self._Vr @ dAT_r) / self._sr[:, None])
        return self.qr.apply_q(T) - dA_c


def solve_linear(
    A: np.ndarray,
    y: np.ndarray,
    rcond: float | None = None,
    exact: bool = True,
    overwrite_a: bool = False,
    blocked: bool = False,
) -> LinearSolution:
    """``c = A^+ y`` (step 4) with the factors the VP Jacobian reuses.

    Args:
        A: ``(M, P)`` finite matrix, ``M >= P``.
        y: ``(M,)`` right-hand side.
        rcond: relative cut-off for small singular values (default ``eps * max(M, P)``).
        exact: SVD of R (minimum-norm ``c``, all singular values, condition number, the
            Golub-Pereyra Jacobian). ``False``: a rank-revealing QR of R instead (a basic
            solution with the same residual, no condition number, Kaufman Jacobian only),
            cheaper, for the refinement's inner iterations.
        overwrite_a: let the factorisation destroy ``A`` (saves a copy when ``A`` is
            Fortran-ordered, as :meth:`TorqueRegression.matrix` returns it).
        blocked: factorise ``A`` by the faster compact-WY QR (:class:`HouseholderQR`); the
            same solution in exact arithmetic, other rounding.

    Raises:
        numpy.linalg.LinAlgError: if the SVD does not converge.
        ValueError: if ``A`` is zero, not finite or wide.
    """
    return LinearSolution(
        np.asarray(A, dtype=np.float64),
        np.asarray(y, dtype=np.float64),
        rcond,
        exact,
        overwrite_a,
        blocked,
    )


def projected_jacobian(
    dA_c: np.ndarray,
    dAT_r: np.ndarray,
    sol: LinearSolution,
    method: str = "golub-pereyra",
) -> np.ndarray:
    """Jacobian of the projected residual ``r = (I - A A^+) y`` w.r.t. the breakpoints.

    Args:
        dA_c: ``(M, nb)`` columns ``(dA/db_k) c``.
        dAT_r: ``(P, nb)`` columns ``(dA/db_k)^T r``.
        sol: the solution at the same point.
        method: ``"golub-pereyra"`` (exact) or ``"kaufman"`` (drops the second term).

    Returns:
        ``(M, nb)`` with ``dr/db_k = -(I - U U^T) dA_k c - U S^-1 V^T dA_k^T r``.
    """
    if method not in JACOBIAN_METHODS:
        raise ValueError(f"method must be 'golub-pereyra' or 'kaufman'; got {method!r}")
    return sol.projected_jacobian(dA_c, dAT_r if method == "golub-pereyra" else None)
