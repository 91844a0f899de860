"""The generalising evaluation of a chromosome: hold-out selection error of a regularised fit.

The paper's evaluation (:mod:`problems.quadrotor.scoring.evaluation`) scores a chromosome by its training
error, with the minimum-norm least-squares consequents. On realistic data that rewards
partitions that fit the training torques through ill-determined consequents and predict unseen
data badly (issue 9). This module scores a chromosome as follows:

1. time blocks of the training data are held out (:class:`~problems.quadrotor.scoring.holdout.HoldoutSplit`):
   by default every block in turn (blocked cross-validation), or one selection part;
2. the consequents are fitted on the rest by the regularised least squares of
   :mod:`problems.quadrotor.solve.regularisation`, with the strength chosen by the held-out error
   (or by GCV without any hold-out);
3. the objectives are the mean square and the largest absolute held-out torque error, and
   log10 of the condition number of the augmented (regularised) fit matrix;
4. the refinement (variable projection, Kaufman or Golub-Pereyra) minimises the regularised
   fit residual over the partitions at the chosen strength (the penalty rows do not depend on
   the breakpoints, so the projected Jacobian is the paper's with zero rows appended), on all the
   training data for cross-validation, on the fit part for a single hold-out; the refined genes
   are scored like any chromosome (their strength chosen again) and kept only if they lower
   the held-out error.

With B-spline partitions, breakpoints whose knot intervals do not each hold a share of the fit
samples (:mod:`problems.quadrotor.fuzzy.support`) are rejected before any fit: the chromosome
scores as degenerate, a refined point is not kept (issue 29 item 4: no steep transition the
data do not constrain). The Zadeh family is not checked (the paper's and the generalising
method's searches are unchanged).

The final model is refitted on all the training data with the chosen partitions and strength
(:func:`refit_model`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np

from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel
from problems.quadrotor.fuzzy.genes import check_genes, split_groups
from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES, Entry
from problems.quadrotor.scoring.evaluation import (
    MAX_NFEV,
    ChromosomeEvaluation,
    empty_partition,
    evaluate_with_fit,
    group_breakpoints,
)
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.linear import solve_linear
from problems.quadrotor.solve.normal_equations import solve_penalised
from problems.quadrotor.solve.penalised import PenalisedSystem
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.regularisation import (
    FoldPlan,
    Regulariser,
    choose_lambda,
    choose_lambda_cv,
)
from problems.quadrotor.solve.training import TrainingData

__all__ = [
    "HOLDOUT_OBJECTIVE_NAMES",
    "SplitData",
    "evaluate_generalising",
    "refit_model",
]

#: Objectives of the generalising evaluation, all minimised.
HOLDOUT_OBJECTIVE_NAMES = ("holdout_mse", "holdout_max_abs_error", "log10_cond")


class SplitData:
    """A training set split into fit and selection parts, with the regulariser of the fit.

    Args:
        t: ``(N,)`` sample times [s] (for the time-blocked split).
        q, dq, ddq, tau: ``(N, 3)`` training data.
        split: the hold-out split, or None to fit and score on all the data (the strength is
            then chosen by GCV).
        regulariser: the penalty and the strengths to choose from.
        memberships, entries: the model structure.
        source: description of the data.
        family, consequent_order: the model class (see
            :class:`~problems.quadrotor.solve.training.TrainingData`).

    Attributes:
        full: all the training data (the normalisation ranges of every part are its ranges).
        fit: the fit part (``full`` without a split or with cross-validation folds).
        selection: the selection part of a single hold-out, or None.
        folds: for cross-validation, per fold ``(held, excluded)`` *row* indices of the
            regression matrix (each sample is 3 rows); otherwise None.
        L: the penalty matrix ``(R, P)``.
    """

    def __init__(
        self,
        t: np.ndarray,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        tau: np.ndarray,
        split: HoldoutSplit | None,
        regulariser: Regulariser,
        memberships: int | Sequence[int] = 5,
        entries: Sequence[Entry] = PAPER_ENTRIES,
        source: str | None = None,
        family: Any = "zadeh",
        consequent_order: int = 1,
    ) -> None:
        cls_kw = {"family": family, "consequent_order": consequent_order}
        self.full = TrainingData(q, dq, ddq, tau, memberships, entries, source=source, **cls_kw)
        self.split = split
        self.regulariser = regulariser
        ranges = self.full.regression.ranges
        self.folds: list[tuple[np.ndarray, np.ndarray]] | None = None
        if split is None:
            self.fit, self.selection = self.full, None
        elif split.cross_validation:
            self.fit, self.selection = self.full, None
            n = self.full.regression.n_samples

            def rows(idx: np.ndarray) -> np.ndarray:  # the 3 torque rows of each sample
                return np.concatenate([idx, idx + n, idx + 2 * n])

            self.folds = [(rows(h), rows(e)) for h, e in split.fold_indices(t)]
        else:
            fit_idx, sel_idx = split.indices(t)
            try:
                self.fit = TrainingData(
                    q[fit_idx],
                    dq[fit_idx],
                    ddq[fit_idx],
                    tau[fit_idx],
                    memberships,
                    entries,
                    ranges,
                    **cls_kw,
                )
            except ValueError as exc:
                raise ValueError(
                    f"the fit part of the hold-out split {split.spec()} ({fit_idx.size} of "
                    f"{t.shape[0]} samples) is too small: {exc}"
                ) from None
            self.selection = TrainingData(
                q[sel_idx], dq[sel_idx], ddq[sel_idx], tau[sel_idx], memberships, entries, ranges,
                **cls_kw, predict_only=True,
            )  # fmt: skip
        self.L = _penalty(regulariser, self.full)
        self._S: np.ndarray | None = None
        self._fold_plan: FoldPlan | None = None

    @property
    def S(self) -> np.ndarray:
        """``L^T L``, ``(P, P)`` (computed once)."""
        if self._S is None:
            self._S = self.L.T @ self.L
        return self._S

    @property
    def fold_plan(self) -> FoldPlan | None:
        """The cross-validation folds' :class:`~.regularisation.FoldPlan` (None without folds;
        computed once)."""
        if self.folds is not None and self._fold_plan is None:
            self._fold_plan = FoldPlan(self.folds, 3 * self.fit.regression.n_samples)
        return self._fold_plan

    def with_structure(self, memberships: int | Sequence[int]) -> SplitData:
        """The same split data with other memberships per partition (data arrays shared)."""
        other = copy.copy(self)
        other.full = self.full.with_structure(memberships)
        other.fit = other.full if self.fit is self.full else self.fit.with_structure(memberships)
        if self.selection is not None:
            other.selection = self.selection.with_structure(memberships)
        other.L = _penalty(self.regulariser, other.full)
        other._S = None  # L^T L changes with the structure; the fold plan (rows) does not
        return other

    @property
    def n_genes(self) -> int:
        return self.full.n_genes

    @property
    def memberships(self) -> int | tuple[int, ...]:
        return self.full.memberships

    @property
    def structure(self) -> tuple[int, ...]:
        return self.full.structure

    @property
    def group_sizes(self) -> tuple[int, ...]:
        return self.full.group_sizes


def _penalty(regulariser: Regulariser, data: TrainingData) -> np.ndarray:
    """The penalty matrix of ``data``'s model (entries, structure, family, consequent order)."""
    reg = data.regression
    return regulariser.matrix(reg.entries, reg.structure, reg.family, reg.consequent_order)


#: Linear steps of the generalising evaluation: ``"normal"`` (Cholesky of the normal equations,
#: :mod:`problems.quadrotor.solve.normal_equations`, with the QR path where they would lose accuracy;
#: the default) or ``"qr"`` (Householder QR of the augmented system: the reference).
LINEAR_STEPS = ("normal", "qr")


def _fit(
    data: SplitData,
    bs: list[np.ndarray],
    linear: str,
    above: float | None = None,
    all_scores: bool = False,
):
    """Fit at breakpoints ``bs``: ``(solution, objectives, lambda, fit system)``; None if the
    cross-validation's mean square error is not below ``above`` (the final solve, with its exact
    condition number, is then skipped: a refined point that would be rejected)."""
    A = data.fit.matrix(bs)
    y = data.fit.y
    A_sel = data.selection.matrix(bs) if data.selection is not None else None
    r_held, gram = None, None
    lambdas = data.regulariser.lambdas if data.regulariser.active else (0.0,)
    if data.folds is not None:
        lam, _, r_held, gram = choose_lambda_cv(
            A, y, data.S, lambdas, data.fold_plan, all_scores, above
        )
        if r_held is None or (above is not None and not float(np.mean(r_held * r_held)) < above):
            return None
    elif len(lambdas) == 1:
        lam = lambdas[0]
    else:
        y_sel = data.selection.y if data.selection is not None else None
        lam, _ = choose_lambda(A, y, data.L, lambdas, A_sel, y_sel)
    system = PenalisedSystem.at_strength(data.fit, data.L, A, lam, data.S)
    M = A.shape[0]
    if linear == "normal":
        sol = solve_penalised(A, system, gram=gram)
    else:
        sol = solve_linear(system.augment(A), system.y, overwrite_a=True)
    if r_held is not None:
        r = r_held
    elif A_sel is not None:
        r = data.selection.y - A_sel @ sol.c
    else:
        r = sol.residual[:M]
    obj = np.array([float(np.mean(r * r)), float(np.max(np.abs(r))), sol.log10_cond])
    return sol, obj, lam, system


def _projection(system: PenalisedSystem, jacobian: str, linear: str) -> Projection:
    if linear == "qr":
        return Projection(system, jacobian)
    exact = jacobian == "golub-pereyra"

    def solver(bs):
        return solve_penalised(system.data.matrix(bs), system, exact)

    return Projection(system, jacobian, solver=solver)


def evaluate_generalising(
    genes: np.ndarray,
    data: SplitData,
    refine: bool = True,
    max_nfev: int = MAX_NFEV,
    jacobian: str = "kaufman",
    linear: str = "normal",
    all_scores: bool = False,
) -> ChromosomeEvaluation:
    """Evaluate one chromosome by its regularised fit's hold-out error (module docstring).

    Args:
        genes: ``(data.n_genes,)`` Gray-decoded integers in [0, 65535].
        data: the split training set and its regulariser.
        refine: run the variable-projection refinement.
        max_nfev: residual evaluations allowed to the refinement.
        jacobian: ``"kaufman"`` or ``"golub-pereyra"`` (or ``"2-point"``, finite differences).
        linear: one of :data:`LINEAR_STEPS` (the same objectives to about 1e-10).
        all_scores: score every candidate strength in the cross-validation (the baseline;
            the default stops a candidate once it cannot win, with bit-identical results:
            :func:`~problems.quadrotor.solve.regularisation.choose_lambda_cv`).

    Returns:
        A :class:`~problems.quadrotor.scoring.evaluation.ChromosomeEvaluation` whose objectives are
        :data:`HOLDOUT_OBJECTIVE_NAMES` and whose ``regularisation`` is the chosen strength.
    """
    if linear not in LINEAR_STEPS:
        raise ValueError(f"linear must be one of {', '.join(LINEAR_STEPS)}; got {linear!r}")
    fit_regression = data.fit.regression
    # B-spline partitions: every knot interval must hold training samples (issue 29 item 4);
    # the Zadeh family keeps the paper's and the generalising method's search unchanged
    unsupported = (
        fit_regression.unsupported_interval if fit_regression.family.kind == "bspline" else None
    )
    return evaluate_with_fit(
        genes,
        data.group_sizes,
        data.full.regression.partition_names,
        lambda bs, above=None: _fit(data, bs, linear, above, all_scores),
        lambda system: _projection(system, jacobian, linear),
        refine,
        max_nfev,
        jacobian,
        unsupported,
    )


def refit_model(
    genes: np.ndarray,
    data: SplitData,
    regularisation: float,
    provenance: dict | None = None,
) -> FuzzyInertiaModel:
    """The final model: partitions of ``genes``, consequents refitted on all the training data.

    Args:
        genes: ``(n_genes,)`` the chosen chromosome.
        data: the split training set (its ``full`` part is used).
        regularisation: the dimensionless strength chosen for ``genes`` (0 = none).
        provenance: metadata recorded in the model.
    """
    genes = check_genes(genes, data.n_genes)
    groups = split_groups(genes, data.group_sizes)
    reason = empty_partition(groups, data.full.regression.partition_names)
    if reason:
        raise ValueError(f"cannot fit a model from this chromosome: {reason}")
    bs = group_breakpoints(groups)
    A = data.full.matrix(bs)
    lam = regularisation if data.regulariser.active else 0.0
    system = PenalisedSystem.at_strength(data.full, data.L, A, lam)
    sol = solve_linear(system.augment(A), system.y, overwrite_a=True)
    reg = data.full.regression
    prov = {
        "genes": genes.tolist(),
        "regularisation": {"penalty": data.regulariser.penalty, "lambda": float(regularisation)},
        "holdout": data.split.to_dict() if data.split is not None else None,
        "n_samples": reg.n_samples,
        "data_source": data.full.source,
    }
    prov.update(provenance or {})
    return FuzzyInertiaModel.from_regression(reg, bs, sol.c, prov)
