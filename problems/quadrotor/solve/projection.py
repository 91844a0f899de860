"""The variable-projection objective of the refinement (Nemes 2016, section 6, step 5).

The breakpoints are refined by minimising the projected residual ``r(a) = (I - A A^+) y`` over
the concatenated partition parameters ``a`` (eq. 18, each partition normalised to sum 1) with
``scipy.optimize.least_squares``; the consequents ``c = A^+ y`` are eliminated
(:mod:`problems.quadrotor.solve.linear`). :class:`Projection` supplies the residual and its analytic
Jacobian, chained from the breakpoints to ``a`` by
:func:`problems.quadrotor.fuzzy.partitions.breakpoints_jacobian`::

    dr/da = dr/db  db/da,   dr/db_k = -(I - A A^+) (dA/db_k) c  -  (A^+)^T (dA/db_k)^T r,

with the second term (Golub-Pereyra) dropped for Kaufman's approximation. By default both are
expressed in the frame of ``Q`` of ``A = Q R`` (the same linear model, one application of ``Q``
fewer) and, for Kaufman, ``R`` is factored by a rank-revealing QR instead of the SVD (a basic
solution has the same residual, and the same Kaufman Jacobian since ``(I - P) dA z = 0`` for a
null vector ``z``). The best point seen is tracked, so a failed or interrupted optimisation
still yields it.

With a budget of residual evaluations (:meth:`Projection.start_at`), the Jacobian asked for after
the last one is not computed: ``least_squares`` evaluates the Jacobian at every accepted point,
also after its last allowed residual evaluation, where nothing uses it any more (no residual
follows, and the result is the best point seen, not the optimiser's gradient). Zeros are returned
instead, one Jacobian (about 5 % of a default evaluation) saved whenever the last step is
accepted, with every residual evaluated, and so the refined point, unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from problems.quadrotor.fuzzy.genes import split_groups
from problems.quadrotor.fuzzy.partitions import breakpoints, breakpoints_jacobian
from problems.quadrotor.solve.linear import LinearSolution, solve_linear
from problems.quadrotor.solve.training import TrainingData

__all__ = ["PROJECTION_METHODS", "Projection"]

#: Jacobians of :class:`Projection`: the two analytic ones, and ``"2-point"`` (finite
#: differences of the residual, computed by the optimiser; the naive baseline).
PROJECTION_METHODS = ("golub-pereyra", "kaufman", "2-point")


class Projection:
    """The VP residual and Jacobian over the concatenated, per-partition normalised ``a``.

    Args:
        data: the least-squares system: a training set, or any object with its ``matrix(bs)``,
            ``derivatives(bs)``, ``y`` (e.g. the
            regularised :class:`~problems.quadrotor.scoring.generalising.PenalisedSystem`), and its
            ``group_sizes``; ``x`` has ``K_p - 1`` entries per partition.
        method: one of :data:`PROJECTION_METHODS`; ``"golub-pereyra"`` solves by the SVD
            (exact Jacobian), the others by the cheaper rank-revealing QR.
        rcond: SVD cut-off (see :func:`problems.quadrotor.solve.linear.solve_linear`).
        rotate: residual and Jacobian in the frame of the QR of ``A(x)`` (default: unless
            ``"2-point"``, whose finite differences compare residuals at different points).
        solver: breakpoints -> the linear solution at them (default: ``solve_linear`` of
            ``data.matrix(bs)``); any object with ``c``, ``cost``, ``residual``,
            ``rotated_residual()``, ``rotated_jacobian`` and ``projected_jacobian`` will do,
            e.g. :class:`~problems.quadrotor.solve.normal_equations.NormalSolution`.
        blocked_qr: the default solver factorises by the faster compact-WY QR (see
            :class:`~problems.quadrotor.solve.linear.HouseholderQR`).

    Attributes:
        best_cost: the smallest ``r @ r`` seen (``inf`` before any).
        best_x: ``(n_genes,)`` where it was seen (None before any).
    """

    def __init__(
        self,
        data: TrainingData,
        method: str = "kaufman",
        rcond: float | None = None,
        rotate: bool | None = None,
        solver: Callable[[Sequence[np.ndarray]], Any] | None = None,
        blocked_qr: bool = False,
    ) -> None:
        if method not in PROJECTION_METHODS:
            raise ValueError(
                f"method must be one of {', '.join(map(repr, PROJECTION_METHODS))}; got {method!r}"
            )
        self.data = data
        self.sizes = tuple(data.group_sizes)
        self.rcond = rcond
        self.method = method
        self.rotate = method != "2-point" if rotate is None else rotate
        self.blocked_qr = blocked_qr
        self.solver = self.solve_at if solver is None else solver
        self._key: bytes | None = None  # x of the cached solution
        self._sol: LinearSolution | None = None
        self._bs: list[np.ndarray] | None = None  # its breakpoints
        self.best_cost = np.inf
        self.best_x: np.ndarray | None = None
        self.nfev = 0  # calls to fun
        self._n_residuals = 0  # the length of its last result
        self.max_nfev: int | None = None

    def start_at(self, x: np.ndarray, sol: LinearSolution, max_nfev: int | None = None) -> None:
        """Take ``sol``, already solved at ``x``, as the cached solution and the best point.

        Args:
            x: ``(n_genes,)`` the start.
            sol: the linear solution at ``x``.
            max_nfev: the optimiser's budget of :meth:`fun` calls (its first is at ``x``), if
                any: a :meth:`jac` call after the last is answered by zeros (module docstring).
        """
        self._key, self._sol, self._bs = x.tobytes(), sol, None
        self.best_cost, self.best_x = sol.cost, x.copy()
        self.nfev, self.max_nfev = 0, max_nfev

    def solve_at(self, bs: Sequence[np.ndarray]) -> LinearSolution:
        """The default solver: ``solve_linear`` of ``data.matrix(bs)`` (SVD for Golub-Pereyra,
        the rank-revealing QR of ``R`` otherwise)."""
        return solve_linear(
            self.data.matrix(bs),
            self.data.y,
            self.rcond,
            exact=self.method == "golub-pereyra",
            overwrite_a=True,
            blocked=self.blocked_qr,
        )

    def _solve(self, x: np.ndarray) -> LinearSolution:
        key = x.tobytes()
        if key != self._key:
            bs = [breakpoints(a) for a in split_groups(x, self.sizes)]
            sol = self.solver(bs)
            self._key, self._sol, self._bs = key, sol, bs
            if sol.cost < self.best_cost:
                self.best_cost, self.best_x = sol.cost, x.copy()
        return self._sol

    def _breakpoints(self, x: np.ndarray) -> list[np.ndarray]:
        """The breakpoints of ``x`` (that of the cached solution, after :meth:`_solve`)."""
        if self._bs is None:
            self._bs = [breakpoints(a) for a in split_groups(x, self.sizes)]
        return self._bs

    def fun(self, x: np.ndarray) -> np.ndarray:
        """The (rotated) projected residual at ``x``, ``(3N,)``."""
        self.nfev += 1
        sol = self._solve(x)
        r = sol.rotated_residual() if self.rotate else sol.residual
        self._n_residuals = r.shape[0]
        return r

    def jac(self, x: np.ndarray) -> np.ndarray:
        """Its Jacobian with respect to ``x``, ``(3N, n_genes)`` (an analytic method only)."""
        if self.method not in ("golub-pereyra", "kaufman"):
            raise ValueError(f"no analytic Jacobian for method {self.method!r}")
        if self.max_nfev is not None and self.nfev >= self.max_nfev:
            return np.zeros((self._n_residuals, x.shape[0]))
        sol = self._solve(x)
        groups = split_groups(x, self.sizes)
        der = self.data.derivatives(self._breakpoints(x))
        dAT_r = der.dAT_r(sol.residual) if self.method == "golub-pereyra" else None
        if self.rotate:
            Jb = sol.rotated_jacobian(der.dA_c(sol.c), dAT_r)
        else:
            Jb = sol.projected_jacobian(der.dA_c(sol.c), dAT_r)
        Ja = np.empty((Jb.shape[0], x.shape[0]))
        col_a = col_b = 0
        for a in groups:
            n = a.shape[0]
            Ja[:, col_a : col_a + n] = Jb[:, col_b : col_b + n - 1] @ breakpoints_jacobian(a)
            col_a, col_b = col_a + n, col_b + n - 1
        return Ja
