"""Evaluation of one chromosome of the fuzzy-genetic identification (Nemes 2016, section 6, steps 1-7).

:func:`evaluate_chromosome`:

1. integers -> ``a`` per partition (:mod:`problems.quadrotor.fuzzy.genes`) -> breakpoints ``b``
   (eq. 18);
2.-3. memberships and their derivatives -> regression matrix ``A(b)``, ``tau = A c``
   (:mod:`problems.quadrotor.fuzzy.regression`);
4. ``c = A^+ tau`` by SVD least squares, minimum-norm where ``A`` is rank-deficient
   (:mod:`problems.quadrotor.solve.linear`);
5. ``a`` refined by variable projection: ``scipy.optimize.least_squares`` (trust-region
   reflective, bounds ``a >= 0``) on the projected residual with its analytic Jacobian
   (:mod:`problems.quadrotor.solve.projection`). Since ``b`` depends only on the ratios within a
   partition, each partition's ``a`` is then rescaled to a maximum of 65535 and rounded;
6. ``b`` and ``c`` recomputed for the rounded ``a``; if that point is not better (in mean square
   error) than the start, the start is returned unchanged;
7. the refined integers are returned for Lamarckian write-back.

:func:`evaluate_with_fit` is the same sequence around any linear step (the generalising
evaluation's regularised hold-out fit, :mod:`problems.quadrotor.solve.normal_equations`).

Objectives (all minimised, :data:`OBJECTIVE_NAMES`): the mean square torque error over all 3N
residuals, the maximum absolute torque error and log10 of the condition number
``s_max / s_min`` of ``A`` (:data:`LOG10_COND_SINGULAR` when ``s_min`` is exactly 0). A
degenerate chromosome (an all-zero partition, a failed SVD, non-finite values) gets
:data:`WORST_OBJECTIVES` and a reason instead of raising.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from evo.messages import shown
from problems.quadrotor.fuzzy.genes import check_genes, encode_groups, split_groups
from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.solve.linear import LOG10_COND_SINGULAR, LinearSolution, solve_linear
from problems.quadrotor.solve.projection import PROJECTION_METHODS, Projection
from problems.quadrotor.solve.training import TrainingData

__all__ = [
    "LOG10_COND_SINGULAR",
    "WORST_OBJECTIVES",
    "OBJECTIVE_NAMES",
    "ChromosomeEvaluation",
    "objectives",
    "evaluate_chromosome",
    "evaluate_with_fit",
    "check_refinement_options",
    "empty_partition",
    "refine_partitions",
    "rounded_genes",
]

#: objectives of a degenerate chromosome: finite and worse than any real evaluation.
WORST_OBJECTIVES = (1e30, 1e30, 1e3)
OBJECTIVE_NAMES = ("mse", "max_abs_error", "log10_cond")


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
        regularisation: the dimensionless strength of the regularised linear step (0 for the
            paper's minimum-norm least squares; see :mod:`problems.quadrotor.solve.regularisation`).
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
    regularisation: float = 0.0

    def refined_to(
        self,
        objectives: np.ndarray,
        genes: np.ndarray,
        breakpoints: list[np.ndarray],
        c: np.ndarray,
        rank: int,
        regularisation: float = 0.0,
    ) -> ChromosomeEvaluation:
        """The evaluation of the refined point, keeping this one's start and refinement counts."""
        return ChromosomeEvaluation(
            objectives,
            genes,
            "",
            breakpoints,
            c,
            self.start_objectives,
            self.nfev,
            self.njev,
            bool(np.any(genes != self.genes)),
            rank,
            regularisation,
        )

    @property
    def degenerate(self) -> bool:
        """Whether the chromosome is degenerate (``reason`` says why)."""
        return bool(self.reason)


def objectives(sol: LinearSolution) -> np.ndarray:
    """``(3,)`` objectives of a solution: mean square and max absolute residual, log10 cond."""
    r = sol.residual
    return np.array([float(np.mean(r * r)), float(np.max(np.abs(r))), sol.log10_cond])


def _degenerate(genes: np.ndarray, reason: str) -> ChromosomeEvaluation:
    worst = np.array(WORST_OBJECTIVES, dtype=np.float64)
    return ChromosomeEvaluation(worst, genes.copy(), reason, start_objectives=worst.copy())


def check_refinement_options(jacobian: str, max_nfev: int) -> None:
    """Raise ValueError naming ``jacobian`` or ``max_nfev`` when it is not a valid option."""
    if jacobian not in PROJECTION_METHODS:
        raise ValueError(
            f"jacobian must be 'golub-pereyra', 'kaufman' or '2-point'; got {jacobian!r}"
        )
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int | np.integer) or max_nfev < 1:
        raise ValueError(f"max_nfev must be an integer >= 1; got {shown(max_nfev)}")


def empty_partition(groups: np.ndarray, names) -> str:
    """``""``, or why the chromosome is degenerate: the first partition whose genes are all 0."""
    for name, a in zip(names, groups, strict=True):
        if not np.any(a > 0):
            return f"partition {name} has all-zero genes (no partition)"
    return ""


def refine_partitions(
    proj: Projection, groups: np.ndarray, max_nfev: int, jacobian: str
) -> tuple[int, int]:
    """Step 5: minimise ``proj`` from the normalised ``groups`` with ``least_squares`` (trust-region
    reflective, ``a >= 0``); ``proj`` must have been started (:meth:`Projection.start_at`) and
    tracks the best point seen, which stays usable if the optimiser fails.

    Returns:
        ``(nfev, njev)`` of the optimiser (0, 0 if it failed).
    """
    x0 = np.concatenate([a / a.sum() for a in groups])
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
        return int(res.nfev), int(res.njev or 0)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        return 0, 0  # the best point seen before the failure (tracked by proj) is still usable


def group_breakpoints(groups: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The breakpoints of each partition's ``a`` (eq. 18)."""
    return [breakpoints(a) for a in groups]


def rounded_genes(x: np.ndarray, sizes: Sequence[int]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Step 6: refined ``a`` -> integer genes (each group rescaled to a maximum of 65535, so never
    all zero) and their breakpoints; ``sizes`` are the genes of each partition."""
    genes = encode_groups(split_groups(x, sizes))
    return genes, group_breakpoints(split_groups(genes, sizes))


#: Function evaluations of the local nonlinear refinement per chromosome (the paper's step 6).
MAX_NFEV = 4


def evaluate_chromosome(
    genes: np.ndarray,
    data: TrainingData,
    refine: bool = True,
    max_nfev: int = MAX_NFEV,
    jacobian: str = "kaufman",
    rcond: float | None = None,
    blocked_qr: bool = False,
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
        rcond: SVD cut-off (see :func:`problems.quadrotor.solve.linear.solve_linear`).
        blocked_qr: factorise by the compact-WY QR, about 1.5-2 times faster than ``geqrf``
            (:class:`~problems.quadrotor.solve.linear.HouseholderQR`). Off by default: on the paper's
            noise-free, rank-deficient data the fits reach the rounding floor (mean square
            error 1e-11 to 1e-13) and the refinement's path depends on the rounding, so the
            paper protocol's populations are only reproduced bit for bit with ``geqrf``.

    Returns:
        A :class:`ChromosomeEvaluation`.

    Raises:
        ValueError: for malformed genes (wrong shape, non-integers, out of range) or options.
    """
    data_matrix, y = data.matrix, data.y

    def fit(
        bs: list[np.ndarray], above: float | None = None
    ) -> tuple[LinearSolution, np.ndarray, float, TrainingData]:
        sol = solve_linear(data_matrix(bs), y, rcond, overwrite_a=True, blocked=blocked_qr)
        return sol, objectives(sol), 0.0, data

    return evaluate_with_fit(
        genes,
        data.group_sizes,
        data.regression.partition_names,
        fit,
        lambda system: Projection(system, jacobian, rcond, blocked_qr=blocked_qr),
        refine,
        max_nfev,
        jacobian,
    )


def evaluate_with_fit(
    genes: np.ndarray,
    group_sizes: Sequence[int],
    partition_names: Sequence[str],
    fit: Callable[..., tuple[Any, np.ndarray, float, Any] | None],
    projection: Callable[[Any], Projection],
    refine: bool = True,
    max_nfev: int = MAX_NFEV,
    jacobian: str = "kaufman",
    unsupported: Callable[[list[np.ndarray]], str] | None = None,
) -> ChromosomeEvaluation:
    """Steps 1-7 around any linear step (the paper's, or a regularised hold-out fit).

    Args:
        genes: ``(sum(group_sizes),)`` integers in [0, 65535].
        group_sizes: the genes of each partition, ``K_p - 1``.
        partition_names: the partitions, in gene order (for the reason of an empty one).
        fit: breakpoints -> ``(solution, objectives (3,), strength, system)``: the solution
            (with ``c``, ``cost``, ``rank``) of the least-squares system that the refinement
            minimises, the chromosome's objectives and the regularisation strength (0 for
            none); may raise ValueError or LinAlgError (a degenerate chromosome). The same
            function scores the start and the refined point, so a chromosome's objectives
            depend on its genes alone. For the refined point it is called with the keyword
            ``above``, the start's first objective, and may return None as soon as it knows
            that its own is not lower (the refined point is then rejected, as it would be).
        projection: the system -> the :class:`~problems.quadrotor.solve.projection.Projection` that
            refines it (started at the solution).
        refine, max_nfev, jacobian: as in :func:`evaluate_chromosome`.
        unsupported: breakpoints -> ``""`` or why the data do not support them (e.g. a knot
            interval without samples, :meth:`~problems.quadrotor.fuzzy.regression.
            TorqueRegression.unsupported_interval`); the chromosome is then degenerate, and a
            refined point that is not supported is not kept. None: no check.

    Returns:
        A :class:`ChromosomeEvaluation`: the refined genes are kept only if their first
        objective is lower than the start's.
    """
    genes = check_genes(genes, sum(group_sizes))
    check_refinement_options(jacobian, max_nfev)
    groups = split_groups(genes, group_sizes)
    reason = empty_partition(groups, partition_names)
    if reason:
        return _degenerate(genes, reason)
    bs = group_breakpoints(groups)
    reason = unsupported(bs) if unsupported is not None else ""
    if reason:
        return _degenerate(genes, reason)
    try:
        sol, start, lam, system = fit(bs)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return _degenerate(genes, f"least squares failed: {exc}")
    if not np.all(np.isfinite(start)):
        return _degenerate(genes, "non-finite objectives")
    result = ChromosomeEvaluation(
        start.copy(), genes.copy(), "", bs, sol.c, start.copy(), rank=sol.rank, regularisation=lam
    )
    if not refine:
        return result
    proj = projection(system)
    proj.start_at(np.concatenate([a / a.sum() for a in groups]), sol, max_nfev)
    result.nfev, result.njev = refine_partitions(proj, groups, max_nfev, jacobian)
    if proj.best_cost >= sol.cost:
        return result
    try:
        new_genes, new_bs = rounded_genes(proj.best_x, group_sizes)
        if unsupported is not None and unsupported(new_bs):
            return result  # the refinement moved a knot where the data do not support it
        refitted = fit(new_bs, above=start[0])
    except (ValueError, np.linalg.LinAlgError):
        return result
    if refitted is None:
        return result
    new_sol, new, new_lam, _ = refitted
    if not (np.all(np.isfinite(new)) and new[0] < start[0]):
        return result  # kept only if it fits (or predicts) better
    return result.refined_to(new, new_genes, new_bs, new_sol.c, new_sol.rank, new_lam)
