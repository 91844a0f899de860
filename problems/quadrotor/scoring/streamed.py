"""Least squares over a long flight log in chunks of samples: no ``3N x P`` matrix in memory.

A 500,000-sample log has a regression matrix of 1.5 million x 172 entries (2.1 GB), and the
augmented copy and the QR factorisation of the in-memory path each need as much again. The
triangular factor of a tall matrix can instead be accumulated chunk by chunk (a streamed
Householder QR)::

    [R_k; A_{k+1}] = Q' R_{k+1},     [z_k; y_{k+1}] -> Q'^T [z_k; y_{k+1}] = [z_{k+1}; e],

with ``||e||^2`` added to the residual sum of squares. After the last chunk ``R`` and ``z`` are
those of the QR of the whole matrix (up to the signs of the rows of ``R``), so the penalty rows of
the regularised step are appended to ``R`` and the minimum-norm solution is computed from the
small ``(P + R_pen) x P`` system by :func:`~problems.quadrotor.solve.linear.solve_linear`: the same
numerics as the in-memory path, in ``O(chunk x P)`` memory. The regression matrix of each chunk
is assembled by a :class:`~problems.quadrotor.fuzzy.regression.TorqueRegression` of the chunk with
the full log's normalisation ranges.

:func:`streamed_refit` is :func:`~problems.quadrotor.scoring.generalising.refit_model` on every sample of
a log whose GA ran on a subset (:mod:`problems.quadrotor.scoring.sample_subset`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from evo.messages import shown
from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel
from problems.quadrotor.fuzzy.genes import check_genes, split_groups
from problems.quadrotor.fuzzy.regression import TorqueRegression, stack_torques
from problems.quadrotor.scoring.evaluation import empty_partition, group_breakpoints
from problems.quadrotor.scoring.generalising import SplitData
from problems.quadrotor.solve.linear import HouseholderQR, LinearSolution, solve_linear

__all__ = ["DEFAULT_CHUNK", "StreamedQR", "chunk_systems", "streamed_refit"]

#: Samples per chunk: 3 x 20,000 x 172 x 8 bytes = 83 MB for the paper's structure.
DEFAULT_CHUNK = 20_000


class StreamedQR:
    """The ``R`` factor, ``Q^T y`` and residual sum of squares of a system fed in row chunks.

    Args:
        n_columns: ``P``.

    Attributes:
        R: ``(min(rows, P), P)`` upper triangle of the rows seen so far.
        z: its ``(Q^T y)`` top part.
        residual_ss: the squared norm of the rest of ``Q^T y`` (the least-squares residual of
            an unregularised fit at full column rank).
        sum_squares: the sum of the squared entries of every row seen (``trace(A^T A)``).
        n_rows: rows seen.
    """

    def __init__(self, n_columns: int) -> None:
        self.n_columns = int(n_columns)
        self.R = np.zeros((0, self.n_columns))
        self.z = np.zeros(0)
        self.residual_ss = 0.0
        self.sum_squares = 0.0
        self.n_rows = 0
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []  # rows kept until >= P

    def add(self, A: np.ndarray, y: np.ndarray) -> None:
        """Feed the rows ``A`` ``(m, P)`` with right-hand side ``y`` ``(m,)``."""
        A = np.asarray(A, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if A.ndim != 2 or A.shape[1] != self.n_columns or y.shape != (A.shape[0],):
            raise ValueError(
                f"A must be (m, {self.n_columns}) and y (m,); got {A.shape} and {y.shape}"
            )
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(y))):
            raise ValueError("the rows fed to StreamedQR must be finite")
        self.sum_squares += float(np.einsum("ij,ij->", A, A))
        self.n_rows += A.shape[0]
        self._pending.append((A, y))
        rows = self.R.shape[0] + sum(a.shape[0] for a, _ in self._pending)
        if rows < self.n_columns:
            return
        X = np.asfortranarray(np.vstack([self.R, *(a for a, _ in self._pending)]))
        rhs = np.concatenate([self.z, *(b for _, b in self._pending)])
        self._pending = []
        qr = HouseholderQR(X, overwrite_a=True, blocked=True)
        qy = qr.apply_qt(rhs[:, None])[:, 0]
        P = self.n_columns
        self.R, self.z = qr.R, qy[:P]
        self.residual_ss += float(qy[P:] @ qy[P:])

    def solve(
        self, penalty: np.ndarray | None = None, rcond: float | None = None
    ) -> LinearSolution:
        """The minimum-norm solution of ``[A; penalty] c = [y; 0]`` from the rows seen.

        Returns:
            the :class:`~problems.quadrotor.solve.linear.LinearSolution` of the reduced system
            ``[R; penalty] c = [z; 0]`` (the same ``c``, singular values and condition number as
            the full system's; its ``cost`` plus :attr:`residual_ss` is the full residual's).
            ``rcond`` defaults to ``eps * max(n_rows, P)``, the full system's default.
        """
        P = self.n_columns
        if self._pending or self.R.shape[0] < P:
            raise ValueError(f"fewer rows than columns ({self.n_rows} < {P}): nothing to solve")
        pen = np.zeros((0, P)) if penalty is None else np.asarray(penalty, dtype=np.float64)
        if rcond is None:
            rcond = np.finfo(np.float64).eps * max(self.n_rows + pen.shape[0], P)
        X = np.asfortranarray(np.vstack([self.R, pen]))
        return solve_linear(
            X,
            np.concatenate([self.z, np.zeros(pen.shape[0])]),
            rcond,
            overwrite_a=True,
            blocked=True,
        )


def chunk_systems(
    regression: TorqueRegression,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    tau: np.ndarray,
    bs: Sequence[np.ndarray],
    chunk: int = DEFAULT_CHUNK,
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield ``(A_chunk, y_chunk)`` of consecutive chunks of samples at breakpoints ``bs``.

    Each chunk's matrix is that of the structure of ``regression`` (entries, memberships and
    normalisation ranges) on the chunk's samples, rows component-major within the chunk.
    """
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer of samples; got {shown(chunk)}")
    n = np.asarray(q).shape[0]
    for i in range(0, n, int(chunk)):
        j = min(n, i + int(chunk))
        part = TorqueRegression(
            q[i:j], dq[i:j], ddq[i:j], regression.memberships, regression.entries,
            regression.ranges, regression.family, regression.consequent_order,
        )  # fmt: skip
        yield part.matrix(bs), stack_torques(tau[i:j])


def streamed_refit(
    genes: np.ndarray,
    data: SplitData,
    regularisation: float,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    tau: np.ndarray,
    provenance: dict | None = None,
    chunk: int = DEFAULT_CHUNK,
) -> FuzzyInertiaModel:
    """:func:`~problems.quadrotor.scoring.generalising.refit_model` on the samples ``q, dq, ddq, tau``.

    Args:
        genes: ``(n_genes,)`` the chosen chromosome.
        data: the split training set the GA used (a subset of the log, or the log): its
            structure, normalisation ranges, penalty and hold-out are the model's.
        regularisation: the dimensionless strength chosen for ``genes`` (0 = none).
        q, dq, ddq, tau: ``(N, 3)`` every sample of the log.
        provenance: metadata recorded in the model.
        chunk: samples per chunk.

    Raises:
        ValueError: for a degenerate chromosome, bad shapes or a log with fewer equations
            than linear parameters.
    """
    genes = check_genes(genes, data.n_genes)
    reg = data.full.regression
    groups = split_groups(genes, data.group_sizes)
    reason = empty_partition(groups, reg.partition_names)
    if reason:
        raise ValueError(f"cannot fit a model from this chromosome: {reason}")
    bs = group_breakpoints(groups)
    arrays = [np.asarray(a, dtype=np.float64) for a in (q, dq, ddq, tau)]
    n = arrays[0].shape[0]
    if any(a.shape != (n, 3) for a in arrays):
        raise ValueError(f"q, dq, ddq and tau must all be (N, 3); got {[a.shape for a in arrays]}")
    acc = StreamedQR(reg.n_linear)
    for A, y in chunk_systems(reg, *arrays, bs, chunk):
        acc.add(A, y)
    lam = regularisation if data.regulariser.active else 0.0
    # the weight of the in-memory path, sqrt(M s lam) with M s = trace(A^T A) / P
    w = float(np.sqrt(acc.sum_squares / reg.n_linear * lam)) if lam > 0 else 0.0
    sol = acc.solve(w * data.L if w > 0 else None)
    prov = {
        "genes": genes.tolist(),
        "regularisation": {"penalty": data.regulariser.penalty, "lambda": float(regularisation)},
        "holdout": data.split.to_dict() if data.split is not None else None,
        "n_samples": n,
        "data_source": data.full.source,
    }
    prov.update(provenance or {})
    return FuzzyInertiaModel.from_regression(reg, bs, sol.c, prov)
