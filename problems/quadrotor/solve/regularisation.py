"""Regularised linear step of the identification: generalised Tikhonov with a data-chosen strength.

The consequents ``c`` of the fuzzy model are found from ``tau = A(b) c``. On realistic data
(unequal inertias, an exciting but finite flight) ``A`` is ill-conditioned: rules whose
memberships barely meet the data, and rules in holes of the (phi, theta) coverage, are fixed by
the torques only weakly or not at all, and the minimum-norm solution sets them to whatever fits
the training noise and rounding. Such a model fits the training torques and predicts nothing
(issue 9). The regularised step solves instead::

    min_c  ||A c - y||^2 / M  +  lambda * s * ||L c||^2,        s = trace(A^T A) / (M P),

with ``M`` rows and ``P`` columns (``s`` makes ``lambda`` dimensionless and independent of the
number of samples), as the ordinary least-squares problem of the augmented system::

    [ A                  ]       [ y ]
    [ sqrt(M s lambda) L ]  c =  [ 0 ],

so the variable-projection refinement stays analytic: ``L`` does not depend on the breakpoints,
the augmented matrix's derivative is ``[dA/db; 0]``, and the Golub-Pereyra / Kaufman formulas
apply to the augmented system unchanged.

Penalties (``L``):

- ``"smooth"`` (default): differences between the local linear models of neighbouring rules
  on the rule lattice, measured by their mean square over the unit input box:
  ``integral over [0,1]^d of (dc_0 + dc^T x)^2 dx``. Its null space is one global linear
  model per entry (and the constants D11, D12), so a rule the data cannot determine takes the
  trend of its neighbours instead of zero: D stays close to the truth in holes of the coverage
  and positive definite (a plain ridge pulls such rules to 0, far from e.g. D33 ~ 0.9).
- ``"ridge"``: ``L = I`` (classic ridge towards zero consequents).
- ``"none"``: no penalty (the paper's minimum-norm least squares).

``lambda`` is chosen from a log-spaced grid by blocked cross-validation (:func:`choose_lambda_cv`,
every time block of the training data predicted by the fit on the others), by the error on a
single selection part (:func:`choose_lambda`), or by generalised cross-validation (GCV) without
any hold-out. All use the normal equations with a Cholesky factorisation per grid value and fold
(:func:`cholesky_lower`). The cross-validation, as the evaluation calls it, stops fitting a
candidate once the folds it has done hold more error than a complete candidate's total
(best-first, the fold with most of the error first), which skips half to three quarters of the
fold fits with bit-identical results. The solution at the chosen value is then computed by
:mod:`problems.quadrotor.solve.normal_equations` where that keeps the residual's accuracy, and by the
QR factorisation of the augmented system otherwise.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from problems.quadrotor.fuzzy.families import ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.regression import check_structure, entry_shapes, partition_names

__all__ = [
    "PENALTIES",
    "DEFAULT_LAMBDAS",
    "penalty_matrix",
    "Regulariser",
    "augmented_weight",
    "choose_lambda",
    "choose_lambda_cv",
    "FoldPlan",
    "cholesky_lower",
    "cholesky_solve",
    "column_scale",
    "CrossValidationWork",
]

#: Penalty kinds (see the module docstring).
PENALTIES = ("smooth", "ridge", "none")
#: The grid of dimensionless strengths searched by default.
DEFAULT_LAMBDAS = tuple(10.0**k for k in range(-8, 0))


def _box_moments(d: int) -> np.ndarray:
    """``integral over [0,1]^d of X X^T dx`` for ``X = (1, x_1, ..., x_d)``, ``(d+1, d+1)``."""
    M = np.full((d + 1, d + 1), 0.25)
    M[0, :] = M[:, 0] = 0.5
    M[0, 0] = 1.0
    M[np.arange(1, d + 1), np.arange(1, d + 1)] = 1.0 / 3.0
    return M


def _lattice_differences(shape: tuple[int, ...]) -> np.ndarray:
    """Difference operator between neighbouring rules on the ``K_1 x ... x K_d`` rule lattice.

    Returns ``(n_pairs, K_1 ... K_d)``: one row ``e_{l'} - e_l`` per pair of rules that differ by
    one step along one input (row-major rule order, as
    :func:`problems.quadrotor.fuzzy.partitions.tsk_regressors`).
    """
    n = math.prod(shape)
    rows = []
    for idx in itertools.product(*(range(k) for k in shape)):
        here = np.ravel_multi_index(idx, shape)
        for axis in range(len(shape)):
            if idx[axis] + 1 < shape[axis]:
                nxt = list(idx)
                nxt[axis] += 1
                row = np.zeros(n)
                row[here] = -1.0
                row[np.ravel_multi_index(tuple(nxt), shape)] = 1.0
                rows.append(row)
    return np.array(rows).reshape(-1, n)


def penalty_matrix(
    kind: str,
    entries: Sequence,
    memberships: int | Sequence[int],
    family: MembershipFamily | str = ZADEH,
    consequent_order: int = 1,
) -> np.ndarray:
    """The penalty ``L`` for a model structure, ``(n_rows, n_linear)``.

    Args:
        kind: one of :data:`PENALTIES`.
        entries: the model's entries (:class:`problems.quadrotor.fuzzy.regression.Entry`), in column
            order.
        memberships: K, memberships per input, or one K per partition (the entries' inputs in
            order).
        family: the membership family (its count of memberships per K sets the rule lattice).
        consequent_order: 1 (local linear consequents) or 0 (constants: the penalty is then the
            differences of neighbouring rules' constants).

    Returns:
        ``L``; ``(0, n_linear)`` for ``"none"``.
    """
    if kind not in PENALTIES:
        raise ValueError(f"penalty must be one of {', '.join(PENALTIES)}; got {kind!r}")
    fam = parse_family(family)
    structure = check_structure(memberships, partition_names(entries))
    shapes = entry_shapes(entries, [fam.n_memberships(k) for k in structure])
    sizes = [e.n_linear(shape, consequent_order) for e, shape in zip(entries, shapes, strict=True)]
    P = sum(sizes)
    if kind == "none":
        return np.zeros((0, P))
    if kind == "ridge":
        return np.eye(P)
    blocks = []
    for e, n, shape in zip(entries, sizes, shapes, strict=True):
        d = len(e.inputs)
        if d == 0:
            blocks.append(np.zeros((0, n)))
            continue
        # rows: for each neighbour pair, chol(M)^T (c_l' - c_l), so that the squared norm is the
        # mean square over the unit box of the difference of the two local linear models
        n_x = d + 1 if consequent_order else 1
        C = np.linalg.cholesky(_box_moments(d)[:n_x, :n_x]).T  # upper, C^T C = M
        blocks.append(np.kron(_lattice_differences(shape), C))
    return scipy.linalg.block_diag(*blocks)


@dataclass(frozen=True)
class Regulariser:
    """A penalty kind with the grid its strength is chosen from.

    Attributes:
        penalty: one of :data:`PENALTIES`.
        lambdas: dimensionless strengths to choose from (a single value fixes it).
    """

    penalty: str = "smooth"
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS

    def __post_init__(self) -> None:
        if self.penalty not in PENALTIES:
            raise ValueError(f"penalty must be one of {', '.join(PENALTIES)}; got {self.penalty!r}")
        lams = tuple(float(v) for v in np.atleast_1d(np.asarray(self.lambdas, dtype=float)))
        if not lams or not all(np.isfinite(v) and v > 0 for v in lams):
            raise ValueError(
                f"lambdas must be a non-empty sequence of positive numbers; got {self.lambdas!r}"
            )
        object.__setattr__(self, "lambdas", lams)

    @property
    def active(self) -> bool:
        return self.penalty != "none"

    def matrix(
        self,
        entries: Sequence,
        memberships: int | Sequence[int],
        family: MembershipFamily | str = ZADEH,
        consequent_order: int = 1,
    ) -> np.ndarray:
        """``L`` for this structure (see :func:`penalty_matrix`)."""
        return penalty_matrix(self.penalty, entries, memberships, family, consequent_order)


def column_scale(A: np.ndarray) -> float:
    """``s = trace(A^T A) / (M P)``: the mean squared entry of ``A``."""
    return float(np.einsum("ij,ij->", A, A) / A.size)


def augmented_weight(A: np.ndarray, lam: float) -> float:
    """The factor ``sqrt(M s lambda)`` of ``L`` in the augmented system."""
    return float(np.sqrt(A.shape[0] * column_scale(A) * lam))


def cholesky_lower(H: np.ndarray) -> np.ndarray | None:
    """The lower Cholesky factor of the symmetric ``H`` (LAPACK ``potrf``, ``H`` destroyed: it
    must be a temporary), or None if ``H`` is not positive definite.

    ``H.T`` is handed to LAPACK: for a symmetric C-ordered array it is the same matrix in the
    Fortran order ``potrf`` wants, so nothing is copied.
    """
    factor, info = scipy.linalg.lapack.dpotrf(H.T, lower=1, clean=0, overwrite_a=1)
    return factor if info == 0 else None


def cholesky_solve(factor: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``H^-1 b`` from the factor of :func:`cholesky_lower` (LAPACK ``potrs``)."""
    x, info = scipy.linalg.lapack.dpotrs(factor, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
    return x


def _solve_normal(N: np.ndarray, rhs: np.ndarray, S: np.ndarray, w2: float) -> np.ndarray | None:
    """``(N + w2 S)^-1 rhs``, or None if that matrix is not positive definite."""
    factor = cholesky_lower(N + w2 * S)
    return None if factor is None else cholesky_solve(factor, rhs)


def choose_lambda(
    A: np.ndarray,
    y: np.ndarray,
    L: np.ndarray,
    lambdas: Sequence[float],
    A_sel: np.ndarray | None = None,
    y_sel: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """Choose the strength from ``lambdas``: by the selection-part error, or by GCV.

    Args:
        A, y: the fit part, ``(M, P)`` and ``(M,)``.
        L: ``(R, P)`` penalty.
        lambdas: candidate dimensionless strengths.
        A_sel, y_sel: the selection part; if None, generalised cross-validation on the fit part
            (``M ||r||^2 / (M - trace H)^2``) is used.

    Returns:
        ``(lambda, scores)``: the chosen strength and the criterion at every candidate (``inf``
        where the normal matrix was not positive definite).
    """
    N = A.T @ A
    rhs = A.T @ y
    S = L.T @ L
    M = A.shape[0]
    base = M * column_scale(A)
    scores = np.full(len(lambdas), np.inf)
    for i, lam in enumerate(lambdas):
        w2 = base * lam
        if A_sel is not None:
            c = _solve_normal(N, rhs, S, w2)
            if c is None:
                continue
            r = A_sel @ c - y_sel
            scores[i] = float(r @ r)
        else:
            factor = cholesky_lower(N + w2 * S)
            if factor is None:
                continue
            c = cholesky_solve(factor, rhs)
            H = cholesky_solve(factor, N)
            r = A @ c - y
            dof = M - float(np.trace(H))
            scores[i] = float(M * (r @ r) / dof**2) if dof > 0 else np.inf
    if not np.any(np.isfinite(scores)):
        return float(lambdas[-1]), scores
    return float(lambdas[int(np.argmin(scores))]), scores


class FoldPlan:
    """The rows of cross-validation folds grouped into pieces that every fold treats alike.

    Two rows are in the same piece when, for every fold, both or neither are held out and both
    or neither are excluded from its fit (time blocks and the guard strips around them). Each
    fold's held-out and excluded rows are unions of pieces, so one pass over the rows, piece by
    piece, gives every fold's Gram matrix: the total less its excluded pieces'. Summing the
    total from the same pieces keeps that difference accurate where the fold's normal matrix
    is nearly singular (the weakest strengths on rank-deficient data: about 5e-5 relative
    error in the held-out score against QR fold fits, five times less than subtracting an
    independently rounded ``A_e^T A_e`` from ``A^T A``).

    Args:
        folds: per fold ``(held, excluded)`` row indices, ``held`` a subset of ``excluded``.
        n_rows: ``M``.

    Attributes:
        order: ``(M,)`` the rows sorted by piece (each piece contiguous in this order).
        bounds: ``(n_pieces + 1,)`` where each piece starts in ``order``.
        excluded: per fold, the pieces excluded from its fit.
        held: per fold, the pieces it holds out.
        held_positions: per fold, where its held-out rows are in ``order``.
        excluded_rows: per fold, the number of rows excluded from its fit.
    """

    def __init__(self, folds: Sequence[tuple[np.ndarray, np.ndarray]], n_rows: int) -> None:
        signature = np.zeros((n_rows, 2 * len(folds)), dtype=bool)
        for k, (held, excluded) in enumerate(folds):
            signature[held, 2 * k] = True
            signature[excluded, 2 * k + 1] = True
        kinds, piece = np.unique(signature, axis=0, return_inverse=True)
        piece = piece.reshape(-1)
        self.order = np.argsort(piece, kind="stable")
        self.bounds = np.searchsorted(piece[self.order], np.arange(kinds.shape[0] + 1))
        self.held = [np.flatnonzero(kinds[:, 2 * k]) for k in range(len(folds))]
        self.excluded = [np.flatnonzero(kinds[:, 2 * k + 1]) for k in range(len(folds))]
        self.excluded_rows = [int(np.asarray(e).size) for _, e in folds]
        #: per fold, the positions in ``order`` of its held-out rows
        self.held_positions = [
            np.concatenate([np.arange(self.bounds[p], self.bounds[p + 1]) for p in held])
            for held in self.held
        ]
        self.n_rows = n_rows
        #: the folds in the order :func:`choose_lambda_cv` fits them when it may stop early: by
        #: their share of the held-out error at the strength it chose last (a hint that only
        #: changes how much work the search does, never its result)
        self.priority = np.arange(len(folds))

    @property
    def n_pieces(self) -> int:
        return self.bounds.shape[0] - 1

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["priority"] = np.arange(len(self.excluded))  # a copy starts without the hint
        return state


def _fold_systems(A: np.ndarray, y: np.ndarray, plan: FoldPlan):
    """Rows in piece order and every fold's normal equations without penalty.

    Returns ``(As, ys, G, N, b, s)``: the rows of ``A`` and ``y`` in ``plan.order``, ``A^T A``
    (summed from the per-piece Gram matrices), per fold ``(K, P, P)`` its fit rows' Gram matrix
    and ``(K, P)`` their ``A^T y``, and ``s = trace(A^T A) / (M P)``.
    """
    M, P = A.shape
    As, ys = A[plan.order], y[plan.order]  # each piece a contiguous block of rows
    grams = np.empty((plan.n_pieces, P, P))
    rhs = np.empty((plan.n_pieces, P))
    for p, (a, b) in enumerate(zip(plan.bounds[:-1], plan.bounds[1:], strict=True)):
        np.matmul(As[a:b].T, As[a:b], out=grams[p])  # no temporary
        rhs[p] = ys[a:b] @ As[a:b]
    G, g = grams.sum(axis=0), rhs.sum(axis=0)
    K = len(plan.excluded)
    N = np.empty((K, P, P))
    bk = np.empty((K, P))
    for k, excluded in enumerate(plan.excluded):
        N[k] = G
        bk[k] = g
        for p in excluded:
            N[k] -= grams[p]
            bk[k] -= rhs[p]
    s = float(np.trace(G)) / (M * P)  # column_scale(A)
    return As, ys, G, N, bk, s


def _fold_solution(
    N: np.ndarray, b: np.ndarray, S: np.ndarray, w2: float, H: np.ndarray
) -> np.ndarray | None:
    """``(N + w2 S)^-1 b`` with ``H`` as the work array, or None if not positive definite."""
    np.multiply(S, w2, out=H)  # formed just before its factorisation: still in cache
    H += N
    factor = cholesky_lower(H)
    return None if factor is None else cholesky_solve(factor, b)


#: Relative margin by which a candidate's partial held-out error must exceed a complete one's
#: before :func:`choose_lambda_cv` abandons it: far above the rounding of the sums (1e-13), so
#: an abandoned candidate's full score is certainly larger.
_PRUNE_MARGIN = 1e-9


def choose_lambda_cv(
    A: np.ndarray,
    y: np.ndarray,
    S: np.ndarray,
    lambdas: Sequence[float],
    folds: FoldPlan | Sequence[tuple[np.ndarray, np.ndarray]],
    all_scores: bool = True,
    above: float | None = None,
) -> tuple[float, np.ndarray, np.ndarray | None, np.ndarray]:
    """Choose the strength by blocked cross-validation.

    For every fold the consequents are fitted on the rows outside ``excluded`` by the normal
    equations (the fold's Gram matrix from per-piece ones, :class:`FoldPlan`; one Cholesky
    factorisation per fold and candidate) and predict the ``held`` rows. Every row is held out
    by exactly one fold.

    With ``all_scores=False`` the search stops computing a candidate as soon as its held-out
    error summed over the folds done so far exceeds a complete candidate's score (the fold
    errors are non-negative, so its own score can only be larger). It works best-first: the
    next fold fit is always that of the candidate with the smallest partial error, and the folds
    are taken in the order of their share of the error at the strength last chosen with this
    ``plan`` (:attr:`FoldPlan.priority`; one fold often holds most of it). The strength, the
    residuals and the chosen score are bit-identical to the exhaustive search's: the complete
    candidates' scores are formed from the same operations in the same order. On the paper's
    data this skips about 70 % of the fold fits, on noisy sum-of-sines flights about half.
    With ``above`` it also stops the candidates whose score is certainly not below ``above``;
    if that is all of them, it returns a NaN strength and no residuals.

    Args:
        A, y: all the training rows, ``(M, P)`` and ``(M,)``.
        S: ``(P, P)`` ``L^T L`` of the penalty ``L``.
        lambdas: candidate dimensionless strengths (a single one: the held-out residuals at it).
        folds: per fold ``(held, excluded)`` row indices, ``held`` a subset of ``excluded``, or
            their :class:`FoldPlan` (built once per data set by its user).
        all_scores: score every candidate (False: only as far as the choice needs).
        above: with ``all_scores=False``, a mean square error the caller needs to beat (a
            refined point's, which it rejects otherwise), or None.

    Returns:
        ``(lambda, scores, residual, gram)``: the chosen strength, the mean squared held-out
        residual at every candidate (``inf`` where a normal matrix was not positive definite;
        with ``all_scores=False``, NaN where the search stopped early), the held-out residuals
        ``A c_fold - y`` of every row at the chosen strength, ``(M,)`` (None if no candidate
        beats ``above``), and ``A^T A``.
    """
    M, P = A.shape
    plan = folds if isinstance(folds, FoldPlan) else FoldPlan(folds, M)
    As, ys, G, N, b, s = _fold_systems(A, y, plan)
    lams = np.asarray(lambdas, dtype=np.float64)
    # w^2 per fold and strength, (K, n_lam)
    w2 = np.array([(M - n) * s * lams for n in plan.excluded_rows])
    if not all_scores:
        bound = np.inf if above is None else above * M * (1.0 + _PRUNE_MARGIN)
        found = _choose_pruned(As, ys, S, plan, N, b, w2, bound)
        if found is not None:
            best, scores, residual = found
            return float(lambdas[best]) if best >= 0 else math.nan, scores, residual, G
        # no candidate is positive definite in every fold: the exhaustive search's answer
    n_lam = len(lambdas)
    residuals = np.zeros((n_lam, M))
    scores = np.zeros(n_lam)
    C = np.zeros((P, n_lam))
    H = np.empty((P, P))  # a fold's normal matrix at one strength, factored in place
    for k, held in enumerate(plan.held_positions):
        C[:] = 0.0
        for i in range(n_lam):
            if not np.isfinite(scores[i]):
                continue
            c = _fold_solution(N[k], b[k], S, w2[k, i], H)
            if c is None:
                scores[i] = np.inf
                continue
            C[:, i] = c
        r = As[held] @ C - ys[held, None]  # (rows, n_lam): every strength at once
        residuals[:, plan.order[held]] = r.T
        scores += np.einsum("ij,ij->j", r, r)
    scores = np.where(np.isfinite(scores), scores / M, np.inf)
    if not np.any(np.isfinite(scores)):
        return float(lambdas[-1]), scores, residuals[-1], G
    best = int(np.argmin(scores))
    return float(lambdas[best]), scores, residuals[best], G


def _choose_pruned(
    As: np.ndarray,
    ys: np.ndarray,
    S: np.ndarray,
    plan: FoldPlan,
    N: np.ndarray,
    b: np.ndarray,
    w2: np.ndarray,
    bound: float,
) -> tuple[int, np.ndarray, np.ndarray | None] | None:
    """The best-first search of :func:`choose_lambda_cv` (``all_scores=False``), stopping the
    candidates whose summed fold errors exceed ``bound``: ``(best index, scores, residual)``,
    ``(-1, scores, None)`` if the bound stopped every candidate that did not fail, or None if
    every candidate failed."""
    K, n_lam = w2.shape
    M, P = As.shape
    solutions = np.zeros((K, P, n_lam))
    # per candidate (plain Python: a few dozen steps of eight candidates each): the held-out
    # error of the folds done (an estimate, for pruning only), their number, and whether failed
    partial = [0.0] * n_lam
    n_done = [0] * n_lam
    failed = [False] * n_lam
    order = [int(k) for k in plan.priority]
    H = np.empty((P, P))
    while True:
        i, least = -1, math.inf  # the live candidate with the least error (the first if tied)
        for j in range(n_lam):
            if not failed[j] and n_done[j] < K and partial[j] <= bound and partial[j] < least:
                i, least = j, partial[j]
        if i < 0:
            break
        k = order[n_done[i]]
        c = _fold_solution(N[k], b[k], S, w2[k, i], H)
        if c is None:
            failed[i] = True
            continue
        solutions[k, :, i] = c
        held = plan.held_positions[k]
        r = As[held] @ c - ys[held]
        partial[i] += float(r @ r)
        if not math.isfinite(partial[i]):  # as the exhaustive search, which scores it inf
            failed[i] = True
            continue
        n_done[i] += 1
        if n_done[i] == K:
            bound = min(bound, partial[i] * (1.0 + _PRUNE_MARGIN))
    failed = np.array(failed)
    # the others cannot win
    complete = ~failed & (np.array(n_done) == K) & (np.array(partial) <= bound)
    if not complete.any():
        if failed.all():
            return None
        scores = np.where(failed, np.inf, np.nan)
        return -1, scores, None
    # the complete candidates' scores and the residuals exactly as the exhaustive search forms
    # them: per fold, one product for all strengths (the others' columns zero), in fold order
    sums = np.zeros(n_lam)
    residual = np.zeros(M)
    fold_r = []
    for k, held in enumerate(plan.held_positions):
        C = np.where(complete, solutions[k], 0.0)
        r = As[held] @ C - ys[held, None]
        sums += np.einsum("ij,ij->j", r, r)
        fold_r.append(r)
    scores = np.where(complete, sums / M, np.nan)
    scores[failed] = np.inf
    best = int(np.flatnonzero(complete)[np.argmin(scores[complete])])
    for held, r in zip(plan.held_positions, fold_r, strict=True):
        residual[plan.order[held]] = r[:, best]
    share = np.array([float(r[:, best] @ r[:, best]) for r in fold_r])
    plan.priority = np.argsort(-share, kind="stable")
    return best, scores, residual


class CrossValidationWork:
    """The work of :func:`choose_lambda_cv` while active: a context manager counting the fold
    fits (one Cholesky factorisation each) and the searches (one per call), for the benchmarks.

    On entry the two counted steps are swapped for counting wrappers, restored on exit; the
    results are unchanged. One at a time, in the calling thread's process only.

    Attributes:
        fits: fold fits since entry.
        searches: searches since entry.
    """

    def __init__(self) -> None:
        self.fits = 0
        self.searches = 0
        self._steps: tuple | None = None

    def __enter__(self) -> CrossValidationWork:
        global _fold_solution, _fold_systems
        if self._steps is not None:
            raise RuntimeError("CrossValidationWork is already counting")
        fit, systems = self._steps = (_fold_solution, _fold_systems)

        def counted_fit(*args):
            self.fits += 1
            return fit(*args)

        def counted_systems(*args):
            self.searches += 1
            return systems(*args)

        _fold_solution, _fold_systems = counted_fit, counted_systems
        return self

    def __exit__(self, *exc: object) -> None:
        global _fold_solution, _fold_systems
        _fold_solution, _fold_systems = self._steps
        self._steps = None
