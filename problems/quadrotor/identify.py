"""Evaluation of one chromosome of the fuzzy-genetic identification (Nemes 2016, section 6, steps 1-7).

A chromosome is 6 x (K-1) Gray-decoded 16-bit integers (24 for the paper's K = 5), four per
partition in the order D13(theta), D22(phi), D23(phi), D23(theta), D33(phi), D33(theta). Its
evaluation (:func:`evaluate_chromosome`):

1. integers -> ``a`` per partition -> breakpoints ``b`` (eq. 18);
2.-3. memberships and their derivatives -> regression matrix ``A(b)``, ``tau = A c``
   (:mod:`problems.quadrotor.regression`);
4. ``c = A^+ tau`` by SVD least squares, minimum-norm where ``A`` is rank-deficient (singular
   values below ``rcond * s_max`` are dropped; ``rcond`` defaults to ``eps * max(A.shape)``,
   as in ``numpy.linalg.lstsq``). The thin SVD is computed as ``A = Q R`` (Householder, ``Q``
   never formed) and ``R = U_R S V^T``, which costs about one ``numpy.linalg.lstsq``;
5. ``a`` refined by variable projection: ``scipy.optimize.least_squares`` (trust-region
   reflective, bounds ``a >= 0``) on the projected residual ``r(a) = (I - A A^+) tau`` with its
   analytic Jacobian (Golub-Pereyra, or Kaufman's approximation, the default, which drops the
   second term)::

       dr/db_k = -(I - A A^+) (dA/db_k) c  -  (A^+)^T (dA/db_k)^T r,

   chained to ``a`` through eq. 18. Inside the refinement the residual and Jacobian are
   expressed in the frame of ``Q`` (the same linear model, one application of ``Q`` fewer) and,
   for Kaufman, ``R`` is factored by a rank-revealing QR instead of the SVD (a basic solution
   has the same residual, and the same Kaufman Jacobian since ``(I - P) dA z = 0`` for a null
   vector ``z``). Since ``b`` depends only on the ratios within a partition, each partition's
   ``a`` is then rescaled to a maximum of 65535 and rounded;
6. ``b`` and ``c`` recomputed for the rounded ``a``; if that point is not better (in mean square
   error) than the start, the start is returned unchanged;
7. the refined integers are returned for Lamarckian write-back.

Objectives (all minimised): the mean square torque error over all 3N residuals, the maximum
absolute torque error and log10 of the condition number ``s_max / s_min`` of ``A``
(:data:`LOG10_COND_SINGULAR` when ``s_min`` is exactly 0). A degenerate chromosome (an all-zero
partition, a failed SVD, non-finite values) gets :data:`WORST_OBJECTIVES` and a reason instead
of raising.

:class:`FuzzyInertiaModel` is an identified model: inertia matrix, inverse dynamics, JSON
save/load.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.optimize

from evo.atomic import atomic_write
from problems.quadrotor.fuzzy import (
    TSKSystem,
    _check_memberships,
    breakpoints,
    breakpoints_jacobian,
    knots,
)
from problems.quadrotor.regression import (
    COORDINATES,
    PAPER_ENTRIES,
    Entry,
    TorqueRegression,
    stack_torques,
)

__all__ = [
    "GENE_BITS",
    "GENE_MAX",
    "LOG10_COND_SINGULAR",
    "WORST_OBJECTIVES",
    "OBJECTIVE_NAMES",
    "TrainingData",
    "ChromosomeEvaluation",
    "decode_genes",
    "encode_groups",
    "uniform_genes",
    "LinearSolution",
    "solve_linear",
    "projected_jacobian",
    "evaluate_chromosome",
    "FuzzyInertiaModel",
    "fit_model",
    "load_model",
]

GENE_BITS = 16
GENE_MAX = (1 << GENE_BITS) - 1
#: log10 condition number reported when the smallest singular value is exactly zero.
LOG10_COND_SINGULAR = 400.0
#: objectives of a degenerate chromosome: finite and worse than any real evaluation.
WORST_OBJECTIVES = (1e30, 1e30, 1e3)
OBJECTIVE_NAMES = ("mse", "max_abs_error", "log10_cond")


# --------------------------------------------------------------------------------------------
# training data
# --------------------------------------------------------------------------------------------


class TrainingData:
    """A training set with its precomputed regression constants (arrays only; picklable).

    Args:
        q, dq, ddq, tau: ``(N, 3)`` attitude, rates, accelerations and generalised torques.
        memberships: K, memberships per partition.
        entries: model structure (default the paper's).
        ranges: ``(3, 2)`` normalisation ranges (default the training range).
        source: free text (e.g. the data file) recorded in the provenance of fitted models.
    """

    def __init__(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        tau: np.ndarray,
        memberships: int = 5,
        entries: Sequence[Entry] = PAPER_ENTRIES,
        ranges: np.ndarray | None = None,
        source: str | None = None,
    ) -> None:
        self.regression = TorqueRegression(q, dq, ddq, memberships, entries, ranges)
        tau = np.asarray(tau, dtype=np.float64)
        if tau.shape != (self.regression.n_samples, 3):
            raise ValueError(
                f"tau must have shape ({self.regression.n_samples}, 3) like q; got {tau.shape}"
            )
        if not np.all(np.isfinite(tau)):
            raise ValueError("tau must be finite")
        self.y = stack_torques(tau)
        self.source = source
        reg = self.regression
        if 3 * reg.n_samples < reg.n_linear:
            raise ValueError(
                f"the model has {reg.n_linear} linear parameters ({len(reg.entries)} entries, "
                f"{reg.memberships} memberships) but the data give only 3 x {reg.n_samples} = "
                f"{3 * reg.n_samples} equations; use at least {-(-reg.n_linear // 3)} samples"
            )

    @classmethod
    def from_dataset(cls, df: Any, **kwargs: Any) -> TrainingData:
        """Build from a data-set table (:mod:`problems.quadrotor.data`)."""
        from problems.quadrotor.data import dataset_arrays

        _, q, dq, ddq, tau = dataset_arrays(df)
        return cls(q, dq, ddq, tau, **kwargs)

    @property
    def memberships(self) -> int:
        return self.regression.memberships

    @property
    def n_partitions(self) -> int:
        return len(self.regression.partitions)

    @property
    def n_genes(self) -> int:
        """Genes per chromosome: (K - 1) per partition."""
        return self.n_partitions * (self.memberships - 1)


# --------------------------------------------------------------------------------------------
# step 1: genes <-> a
# --------------------------------------------------------------------------------------------


def _check_genes(genes: np.ndarray, n_genes: int | None = None) -> np.ndarray:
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
        :func:`problems.quadrotor.fuzzy.breakpoints`).
    """
    per = _check_memberships(memberships) - 1
    arr = _check_genes(genes)
    if arr.shape[0] % per:
        raise ValueError(f"genes must hold a multiple of K - 1 = {per} values; got {arr.shape[0]}")
    return [g.astype(np.float64) for g in arr.reshape(-1, per)]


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


def uniform_genes(n_partitions: int = 6, memberships: int = 5) -> np.ndarray:
    """Genes of uniform partitions (all a equal, at the maximum)."""
    return np.full(n_partitions * (memberships - 1), GENE_MAX, dtype=np.int64)


# --------------------------------------------------------------------------------------------
# step 4: SVD least squares
# --------------------------------------------------------------------------------------------


class LinearSolution:
    """Minimum-norm least-squares solution of ``A c = y`` through ``A = Q R``, ``R = U_R S V^T``.

    ``A`` is factored by Householder QR (``Q`` kept as reflectors, never formed) and ``R`` by
    the SVD, so ``A = (Q U_R) S V^T`` is the thin SVD of ``A`` at about the cost of one
    ``numpy.linalg.lstsq``. Singular values below ``rcond * s_max`` are dropped (rank).

    Attributes:
        c: ``(P,)`` minimum-norm solution.
        residual: ``(M,)`` ``y - A c``.
        s: ``(P,)`` all singular values of ``A``, descending.
        rank: numerical rank.
        log10_cond: ``log10(s_max / s_min)`` (:data:`LOG10_COND_SINGULAR` if ``s_min = 0``).
    """

    def __init__(
        self,
        A: np.ndarray,
        y: np.ndarray,
        rcond: float | None = None,
        exact: bool = True,
        overwrite_a: bool = False,
    ) -> None:
        if not np.all(np.isfinite(A)):
            raise ValueError("the regression matrix A has non-finite entries")
        M, P = A.shape
        if M < P:
            raise ValueError(f"A must have at least as many rows as columns; got shape {A.shape}")
        (self._qr, self._tau), _ = scipy.linalg.qr(
            A, mode="raw", check_finite=False, overwrite_a=overwrite_a
        )
        R = np.triu(self._qr[:P, :P])
        if rcond is None:
            rcond = np.finfo(np.float64).eps * max(M, P)
        self._P = P
        self.exact = exact
        if exact:
            Ur, s, Vt = _svd(R)
            if not s.size or not s[0] > 0:
                raise ValueError("the regression matrix A is zero")
            rank = int(np.count_nonzero(s > rcond * s[0]))
            self._Ur, self._sr, self._Vr = Ur[:, :rank], s[:rank], Vt[:rank]
            self._z = self._apply_Qt(y[:, None])[:, 0]  # Q^T y, (M,)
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
            self._z = self._apply_Qt(y[:, None])[:, 0]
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
        # A c = Q [R c; 0]: A itself may have been overwritten by the factorisation
        self._Rc = R @ c
        self.residual = y - self._apply_Q(self._Rc[:, None])[:, 0]

    def rotated_residual(self) -> np.ndarray:
        """``Q^T (y - A c)`` (full ``Q`` of the QR of A), ``(M,)``: same norm as the residual."""
        r = self._z.copy()
        r[: self._P] -= self._Rc
        return r

    def _apply_Qt(self, X: np.ndarray) -> np.ndarray:
        out, _, info = scipy.linalg.lapack.dormqr(
            "L", "T", self._qr, self._tau, X, lwork=max(1, 64 * X.shape[1])
        )
        if info != 0:
            raise np.linalg.LinAlgError(f"dormqr failed (info={info})")
        return out

    def _apply_Q(self, top: np.ndarray) -> np.ndarray:
        X = np.zeros((self._qr.shape[0], top.shape[1]), order="F")
        X[: self._P] = top
        out, _, info = scipy.linalg.lapack.dormqr(
            "L", "N", self._qr, self._tau, X, lwork=max(1, 64 * X.shape[1])
        )
        if info != 0:
            raise np.linalg.LinAlgError(f"dormqr failed (info={info})")
        return out

    def rotated_jacobian(self, dA_c: np.ndarray, dAT_r: np.ndarray | None = None) -> np.ndarray:
        """``Q^T`` times :meth:`projected_jacobian`: one application of ``Q`` instead of two.

        Paired with :meth:`rotated_residual` at the same point this is the same linear model
        (``Q`` is orthogonal), so a trust-region step computed from it is the same.
        """
        if dAT_r is not None and not self.exact:
            raise ValueError("the Golub-Pereyra term needs an exact (SVD) solution")
        J = -self._apply_Qt(np.asfortranarray(dA_c))
        W = J[: self._P]  # -(Q^T dA_c) top rows
        T = self._Ur @ (self._Ur.T @ W)
        if dAT_r is not None:
            T += self._Ur @ ((self._Vr @ dAT_r) / self._sr[:, None])
        J[: self._P] -= T
        return J

    def range_basis(self) -> np.ndarray:
        """``U`` ``(M, rank)``: orthonormal basis of the numerical range of ``A``."""
        return self._apply_Q(self._Ur)

    def projected_jacobian(self, dA_c: np.ndarray, dAT_r: np.ndarray | None = None) -> np.ndarray:
        """``-(I - U U^T) dA_c - U S^-1 V^T dAT_r`` (the second term skipped if None)."""
        if dAT_r is not None and not self.exact:
            raise ValueError("the Golub-Pereyra term needs an exact (SVD) solution")
        W = self._apply_Qt(np.asfortranarray(dA_c))[: self._P]
        T = self._Ur @ (self._Ur.T @ W)
        if dAT_r is not None:
            T -= self._Ur @ ((self._Vr @ dAT_r) / self._sr[:, None])
        return self._apply_Q(T) - dA_c


def _svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        return scipy.linalg.svd(A, full_matrices=False, check_finite=False, lapack_driver="gesdd")
    except np.linalg.LinAlgError:
        # gesdd occasionally fails to converge where the slower QR-iteration driver succeeds
        return scipy.linalg.svd(A, full_matrices=False, check_finite=False, lapack_driver="gesvd")


def solve_linear(
    A: np.ndarray,
    y: np.ndarray,
    rcond: float | None = None,
    exact: bool = True,
    overwrite_a: bool = False,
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

    Raises:
        numpy.linalg.LinAlgError: if the SVD does not converge.
        ValueError: if ``A`` is zero, not finite or wide.
    """
    return LinearSolution(
        np.asarray(A, dtype=np.float64), np.asarray(y, dtype=np.float64), rcond, exact, overwrite_a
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
    if method not in ("golub-pereyra", "kaufman"):
        raise ValueError(f"method must be 'golub-pereyra' or 'kaufman'; got {method!r}")
    return sol.projected_jacobian(dA_c, dAT_r if method == "golub-pereyra" else None)


# --------------------------------------------------------------------------------------------
# steps 1-7
# --------------------------------------------------------------------------------------------


@dataclass
class ChromosomeEvaluation:
    """The outcome of :func:`evaluate_chromosome`.

    Attributes:
        objectives: ``(3,)`` mse, max |error|, log10 condition number.
        genes: ``(n_genes,)`` int64 refined genes (the input genes when not refined or not
            improved).
        reason: ``""`` or why the chromosome is degenerate.
        breakpoints: per partition ``(K - 2,)`` breakpoints of ``genes`` (None if degenerate).
        c: ``(n_linear,)`` consequent parameters (None if degenerate).
        start_objectives: ``(3,)`` objectives of the input genes before refinement.
        nfev, njev: function and Jacobian evaluations of the refinement.
        refined: whether the returned genes differ from the input.
        rank: numerical rank of A (a singular A shows as ``objectives[2] >= LOG10_COND_SINGULAR``).
    """

    objectives: np.ndarray
    genes: np.ndarray
    reason: str = ""
    breakpoints: list[np.ndarray] | None = None
    c: np.ndarray | None = None
    start_objectives: np.ndarray | None = None
    nfev: int = 0
    njev: int = 0
    refined: bool = False
    rank: int = 0

    @property
    def degenerate(self) -> bool:
        return bool(self.reason)


def _objectives(sol: LinearSolution) -> np.ndarray:
    r = sol.residual
    return np.array([float(np.mean(r * r)), float(np.max(np.abs(r))), sol.log10_cond])


def _degenerate(genes: np.ndarray, reason: str) -> ChromosomeEvaluation:
    worst = np.array(WORST_OBJECTIVES, dtype=np.float64)
    return ChromosomeEvaluation(worst, genes.copy(), reason, start_objectives=worst.copy())


def _group_breakpoints(groups: Sequence[np.ndarray]) -> list[np.ndarray]:
    return [breakpoints(a) for a in groups]


class _Projection:
    """The VP residual and Jacobian over the concatenated, per-group normalised ``a``."""

    def __init__(
        self,
        data: TrainingData,
        n_groups: int,
        per: int,
        rcond,
        method: str,
        rotate: bool | None = None,
    ) -> None:
        self.data = data
        self.n_groups = n_groups
        self.per = per
        self.rcond = rcond
        self.method = method
        # residual and Jacobian in the frame of the QR of A(x) (saves an application of Q);
        # not for finite differences, which compare residuals at different points
        self.rotate = method != "2-point" if rotate is None else rotate
        self._key: bytes | None = None
        self._sol: LinearSolution | None = None
        self.best_cost = np.inf
        self.best_x: np.ndarray | None = None

    def _solve(self, x: np.ndarray) -> LinearSolution:
        key = x.tobytes()
        if key != self._key:
            groups = x.reshape(self.n_groups, self.per)
            bs = _group_breakpoints(groups)
            sol = solve_linear(
                self.data.regression.matrix(bs),
                self.data.y,
                self.rcond,
                exact=self.method == "golub-pereyra",
                overwrite_a=True,
            )
            self._key, self._sol = key, sol
            cost = float(sol.residual @ sol.residual)
            if cost < self.best_cost:
                self.best_cost, self.best_x = cost, x.copy()
        return self._sol

    def fun(self, x: np.ndarray) -> np.ndarray:
        sol = self._solve(x)
        return sol.rotated_residual() if self.rotate else sol.residual

    def jac(self, x: np.ndarray) -> np.ndarray:
        sol = self._solve(x)
        groups = x.reshape(self.n_groups, self.per)
        bs = _group_breakpoints(groups)
        der = self.data.regression.derivatives(bs)
        dAT_r = der.dAT_r(sol.residual) if self.method == "golub-pereyra" else None
        if self.rotate:
            Jb = sol.rotated_jacobian(der.dA_c(sol.c), dAT_r)
        else:
            Jb = sol.projected_jacobian(der.dA_c(sol.c), dAT_r)
        nb = self.per - 1
        Ja = np.empty((Jb.shape[0], x.shape[0]))
        for g in range(self.n_groups):
            Ja[:, g * self.per : (g + 1) * self.per] = Jb[
                :, g * nb : (g + 1) * nb
            ] @ breakpoints_jacobian(groups[g])
        return Ja


def evaluate_chromosome(
    genes: np.ndarray,
    data: TrainingData,
    refine: bool = True,
    max_nfev: int = 4,
    jacobian: str = "kaufman",
    rcond: float | None = None,
) -> ChromosomeEvaluation:
    """Evaluate one chromosome (steps 1-7); never raises on a degenerate chromosome.

    Args:
        genes: ``(data.n_genes,)`` Gray-decoded integers in [0, 65535].
        data: the training set.
        refine: run the variable-projection refinement (steps 5-7).
        max_nfev: maximum residual evaluations of the refinement (``least_squares``).
        jacobian: ``"kaufman"`` (default) or ``"golub-pereyra"`` (analytic), or ``"2-point"``
            (finite differences of the projected residual: the naive baseline, for benchmarks).
            Kaufman's Jacobian drops the term with ``S^-1``, which on rank-deficient A (the
            paper's equal inertias: 5 singular values at 1e-17 s_max) amplifies rounding; it
            is cheaper and, on the paper's data, converges further per iteration.
        rcond: SVD cut-off (see :func:`solve_linear`).

    Returns:
        A :class:`ChromosomeEvaluation`.

    Raises:
        ValueError: for malformed genes (wrong shape, non-integers, out of range) or options.
    """
    genes = _check_genes(genes, data.n_genes)
    if jacobian not in ("golub-pereyra", "kaufman", "2-point"):
        raise ValueError(
            f"jacobian must be 'golub-pereyra', 'kaufman' or '2-point'; got {jacobian!r}"
        )
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int | np.integer) or max_nfev < 1:
        raise ValueError(f"max_nfev must be an integer >= 1; got {max_nfev!r}")
    per = data.memberships - 1
    groups = list(genes.reshape(-1, per).astype(np.float64))  # checked above: n_genes = k * per
    names = data.regression.partition_names
    for name, a in zip(names, groups, strict=True):
        if not np.any(a > 0):
            return _degenerate(genes, f"partition {name} has all-zero genes (no partition)")
    bs = _group_breakpoints(groups)
    try:
        sol = solve_linear(data.regression.matrix(bs), data.y, rcond, overwrite_a=True)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return _degenerate(genes, f"least squares failed: {exc}")
    start = _objectives(sol)
    if not np.all(np.isfinite(start)):
        return _degenerate(genes, "non-finite objectives")
    result = ChromosomeEvaluation(
        start.copy(), genes.copy(), "", bs, sol.c, start.copy(), rank=sol.rank
    )
    if not refine:
        return result

    x0 = np.concatenate([a / a.sum() for a in groups])
    proj = _Projection(data, len(groups), per, rcond, jacobian)
    proj._key, proj._sol = x0.tobytes(), sol
    proj.best_cost, proj.best_x = float(sol.residual @ sol.residual), x0.copy()
    try:
        res = scipy.optimize.least_squares(
            proj.fun,
            x0,
            jac=proj.jac if jacobian != "2-point" else "2-point",
            bounds=(0.0, np.inf),
            method="trf",
            max_nfev=int(max_nfev),
            x_scale="jac",
        )
        result.nfev, result.njev = int(res.nfev), int(res.njev or 0)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        pass  # the best point seen before the failure (tracked by proj) is still usable
    if proj.best_cost >= float(sol.residual @ sol.residual):
        return result
    best = proj.best_x.reshape(len(groups), per)
    try:
        new_genes = encode_groups(best)  # each group rescaled to a maximum of 65535: never all zero
        new_groups = list(new_genes.reshape(-1, per).astype(np.float64))
        new_bs = _group_breakpoints(new_groups)
        new_sol = solve_linear(data.regression.matrix(new_bs), data.y, rcond, overwrite_a=True)
    except (ValueError, np.linalg.LinAlgError):
        return result
    new = _objectives(new_sol)
    if not (np.all(np.isfinite(new)) and new[0] < start[0]):
        return result
    return ChromosomeEvaluation(
        new,
        new_genes,
        "",
        new_bs,
        new_sol.c,
        start,
        result.nfev,
        result.njev,
        bool(np.any(new_genes != genes)),
        new_sol.rank,
    )


# --------------------------------------------------------------------------------------------
# the identified model
# --------------------------------------------------------------------------------------------


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    return value


class FuzzyInertiaModel:
    """An identified inertia matrix: TSK systems for the unknown entries (eq. 22-23).

    Args:
        entries: the structure.
        memberships: K.
        ranges: ``(3, 2)`` normalisation ranges ``[lo, hi]`` per coordinate.
        breakpoints: one ``(K - 2,)`` array per partition (order of the entries' inputs).
        consequents: ``(n_linear,)`` in the column order of the regression matrix.
        provenance: free JSON-able metadata (data file, seed, objectives, genes ...).
    """

    FORMAT = "fuzzygenetic.FuzzyInertiaModel/1"

    def __init__(
        self,
        entries: Sequence[Entry],
        memberships: int,
        ranges: np.ndarray,
        breakpoints: Sequence[np.ndarray],
        consequents: np.ndarray,
        provenance: dict | None = None,
    ) -> None:
        self.entries = tuple(entries)
        self.memberships = int(memberships)
        self.ranges = np.asarray(ranges, dtype=np.float64)
        if self.ranges.shape != (3, 2):
            raise ValueError(f"ranges must have shape (3, 2); got {self.ranges.shape}")
        n_parts = sum(len(e.inputs) for e in self.entries)
        if len(breakpoints) != n_parts:
            raise ValueError(f"breakpoints must hold {n_parts} arrays; got {len(breakpoints)}")
        self.breakpoints = [knots(b)[1:-1] for b in breakpoints]
        for b in self.breakpoints:
            if b.shape != (self.memberships - 2,):
                raise ValueError(
                    f"each breakpoint array must have shape ({self.memberships - 2},); got {b.shape}"
                )
        c = np.asarray(consequents, dtype=np.float64)
        sizes = [e.n_linear(self.memberships) for e in self.entries]
        if c.shape != (sum(sizes),):
            raise ValueError(f"consequents must have shape ({sum(sizes)},); got {c.shape}")
        self.consequents = c
        self.provenance = dict(provenance or {})
        self._systems: dict[str, TSKSystem | float] = {}
        off, p = 0, 0
        for e, n in zip(self.entries, sizes, strict=True):
            ce = c[off : off + n]
            off += n
            if not e.inputs:
                self._systems[e.name] = float(ce[0])
            else:
                d = len(e.inputs)
                self._systems[e.name] = TSKSystem(self.breakpoints[p : p + d], ce)
                p += d

    @property
    def entry_names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.entries)

    def _normalise(self, q: np.ndarray, inputs: tuple[int, ...]) -> np.ndarray:
        idx = list(inputs)
        return (q[:, idx] - self.ranges[idx, 0]) / (self.ranges[idx, 1] - self.ranges[idx, 0])

    @staticmethod
    def _states(q: np.ndarray, name: str = "q") -> np.ndarray:
        a = np.asarray(q, dtype=np.float64)
        if a.ndim == 1 and a.shape[0] == 3:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(
                f"{name} must have shape (N, 3) ordered (phi, theta, psi); got {a.shape}"
            )
        return a

    def entry(self, name: str, q: np.ndarray) -> np.ndarray:
        """Values of entry ``name`` (e.g. ``"D23"``) at ``q`` ``(N, 3)``, shape ``(N,)``."""
        e = self._entry(name)
        q = self._states(q)
        sys = self._systems[name]
        if not e.inputs:
            return np.full(q.shape[0], sys)
        return sys(self._normalise(q, e.inputs))

    def _entry(self, name: str) -> Entry:
        for e in self.entries:
            if e.name == name:
                return e
        raise ValueError(f"unknown entry {name!r}; the model has {', '.join(self.entry_names)}")

    def entry_values(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Every identified entry at ``q`` ``(N, 3)``: name -> ``(N,)`` values (for comparison
        with the truth, e.g. :func:`problems.quadrotor.model.inertia_matrix`)."""
        return {e.name: self.entry(e.name, q) for e in self.entries}

    def entry_gradient(self, name: str, q: np.ndarray) -> np.ndarray:
        """dD/dq of entry ``name``, shape ``(N, 3)`` (chain rule through the normalisation)."""
        e = self._entry(name)
        q = self._states(q)
        out = np.zeros((q.shape[0], 3))
        if e.inputs:
            g = self._systems[name].gradient(self._normalise(q, e.inputs))
            idx = list(e.inputs)
            out[:, idx] = g / (self.ranges[idx, 1] - self.ranges[idx, 0])
        return out

    def inertia_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), shape ``(N, 3, 3)``, symmetric; entries not in the structure are zero."""
        q = self._states(q)
        D = np.zeros((q.shape[0], 3, 3))
        for e in self.entries:
            r, s = e.index
            v = self.entry(e.name, q)
            D[:, r, s] = v
            D[:, s, r] = v
        return D

    def inertia_matrix_gradient(self, q: np.ndarray) -> np.ndarray:
        """dD_ij/dq_k, shape ``(N, 3, 3, 3)`` indexed ``[n, i, j, k]``."""
        q = self._states(q)
        dD = np.zeros((q.shape[0], 3, 3, 3))
        for e in self.entries:
            r, s = e.index
            g = self.entry_gradient(e.name, q)
            dD[:, r, s, :] = g
            dD[:, s, r, :] = g
        return dD

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Inverse dynamics with the identified D (eq. 3), shape ``(N, 3)``."""
        q, dq, ddq = self._states(q), self._states(dq, "dq"), self._states(ddq, "ddq")
        if not (q.shape == dq.shape == ddq.shape):
            raise ValueError(
                f"q, dq and ddq must have the same shape; got {q.shape}, {dq.shape}, {ddq.shape}"
            )
        D = self.inertia_matrix(q)
        dD = self.inertia_matrix_gradient(q)
        G = 0.5 * (dD + dD.transpose(0, 1, 3, 2) - dD.transpose(0, 3, 1, 2))
        return np.einsum("nij,nj->ni", D, ddq) + np.einsum("nijk,nj,nk->ni", G, dq, dq)

    # ---- persistence ---------------------------------------------------------------------

    def to_dict(self) -> dict:
        """A JSON-able description (see :meth:`save`)."""
        return {
            "format": self.FORMAT,
            "structure": {
                "memberships": self.memberships,
                "coordinates": list(COORDINATES),
                "entries": [
                    {"name": e.name, "index": list(e.index), "inputs": list(e.inputs)}
                    for e in self.entries
                ],
            },
            "normalisation_ranges": self.ranges.tolist(),
            "breakpoints": [b.tolist() for b in self.breakpoints],
            "consequents": self.consequents.tolist(),
            "provenance": _jsonable(self.provenance),
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "model") -> FuzzyInertiaModel:
        """Inverse of :meth:`to_dict`; raises ValueError naming the missing or bad field."""
        if not isinstance(d, dict) or d.get("format") != cls.FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise ValueError(f"{source}: not a {cls.FORMAT} document (format={got!r})")
        try:
            st = d["structure"]
            entries = [
                Entry(
                    str(e["name"]),
                    tuple(int(i) for i in e["index"]),
                    tuple(int(i) for i in e["inputs"]),
                )
                for e in st["entries"]
            ]
            return cls(
                entries,
                int(st["memberships"]),
                np.asarray(d["normalisation_ranges"], dtype=np.float64),
                [np.asarray(b, dtype=np.float64) for b in d["breakpoints"]],
                np.asarray(d["consequents"], dtype=np.float64),
                d.get("provenance", {}),
            )
        except KeyError as exc:
            raise ValueError(f"{source}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, atomically (temporary file, then rename)."""
        text = json.dumps(self.to_dict(), indent=1)
        return atomic_write(path, lambda fh: fh.write(text.encode()))

    @classmethod
    def load(cls, path: str | os.PathLike) -> FuzzyInertiaModel:
        """Read a model written by :meth:`save`."""
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_dict(d, source=str(path))


def load_model(path: str | os.PathLike) -> FuzzyInertiaModel:
    """Load a :class:`FuzzyInertiaModel` from JSON."""
    return FuzzyInertiaModel.load(path)


def fit_model(
    genes: np.ndarray,
    data: TrainingData,
    refine: bool = True,
    provenance: dict | None = None,
    **kwargs: Any,
) -> FuzzyInertiaModel:
    """Evaluate ``genes`` on ``data`` and return the identified model.

    Args:
        genes: ``(data.n_genes,)`` integer genes.
        data: the training set.
        refine: run the refinement first.
        provenance: extra metadata (e.g. ``{"data_file": ..., "seed": ...}``); the genes, the
            objectives and the data source are added.
        **kwargs: passed to :func:`evaluate_chromosome`.

    Raises:
        ValueError: if the chromosome is degenerate (the reason is given).
    """
    ev = evaluate_chromosome(genes, data, refine=refine, **kwargs)
    if ev.degenerate:
        raise ValueError(f"cannot fit a model from a degenerate chromosome: {ev.reason}")
    prov = {
        "data_source": data.source,
        "input_genes": np.asarray(genes).tolist(),
        "genes": ev.genes.tolist(),
        "objectives": dict(zip(OBJECTIVE_NAMES, ev.objectives.tolist(), strict=True)),
        "start_objectives": dict(zip(OBJECTIVE_NAMES, ev.start_objectives.tolist(), strict=True)),
        "refined": ev.refined,
        "rank": ev.rank,
        "n_samples": data.regression.n_samples,
    }
    prov.update(provenance or {})
    reg = data.regression
    return FuzzyInertiaModel(reg.entries, reg.memberships, reg.ranges, ev.breakpoints, ev.c, prov)
