"""The grey-box with a physical prior: a rigid body plus a fuzzy correction pulled toward zero.

The model is

    D(q) = W(q)^T I W(q) + D_f(q),

``I`` a constant body tensor (six entries, as the white-box of
:mod:`problems.quadrotor.rigid_body`) and ``D_f`` a fuzzy inertia matrix (every entry on
(phi, theta), uniform cubic B-spline memberships, :data:`DEFAULT_CORRECTIONS`). The torques
are linear in ``x = (I entries, c)``, so the fit is one regularised least squares, the
correction's consequents ``c`` penalised toward zero and ``I`` free:

    min ||A_r p + A_f c - y||^2 / M + lambda s ||c||^2     (s the mean squared entry of A_f).

A rigid vehicle then needs no correction and a vehicle that is no rigid body (a gimbal, a
payload that moves) gets exactly as much as the data support. The strength ``lambda`` and the
correction's class are chosen by the blocked cross-validation of the generalising method
(:class:`~problems.quadrotor.scoring.HoldoutSplit`'s default: 8 time blocks, each predicted
by the fit on the others less 0.25 s guard gaps); ``lambda = inf`` (no correction: the
rigid body alone) is a candidate like any other, preferred on a tie (cross-validation errors
within :data:`ROUNDING_FLOOR` of the torques' mean square), and stronger strengths are
preferred to weaker ones. The chosen candidate is
refitted on every training sample (normal equations accumulated in chunks).

The fit reports how much of the training torque the correction carries (its RMS share) and
how much better the chosen model predicts the held-out blocks than the rigid body alone: a
user learns whether the vehicle needs the fuzzy model at all.

Deterministic: no random numbers, no seed.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from problems.quadrotor.fuzzy import FULL_ENTRIES, FuzzyInertiaModel
from problems.quadrotor.fuzzy.partitions import uniform_breakpoints
from problems.quadrotor.physics.data import dataset_arrays
from problems.quadrotor.physics.model import (
    body_inertia_matrix,
    body_inertia_matrix_gradient,
    euler_lagrange_torques,
    motion_states,
)
from problems.quadrotor.rigid_body import (
    fit_rigid_body_arrays,
    read_tensor_document,
    save_document,
    tensor_dict,
    tensor_from_entries,
    tensor_torque_basis,
)
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.scoring.sample_subset import evaluation_subset
from problems.quadrotor.solve import TrainingData, choose_lambda_cv, column_scale

__all__ = [
    "CorrectionClass",
    "rigid_matrix",
    "DEFAULT_CORRECTIONS",
    "GREYBOX_LAMBDAS",
    "GreyBoxModel",
    "GreyBoxScore",
    "GreyBoxFit",
    "GreyBoxScoring",
    "fit_greybox",
    "refit_candidate",
]


@dataclass(frozen=True)
class CorrectionClass:
    """The fuzzy correction's class: every entry of D on (phi, theta), cubic B-splines.

    Attributes:
        knots: knots per partition (2: no interior knot, 4 memberships per input), or one
            count per partition (in the regression's partition order).
        consequent_order: 0 (constants) or 1 (local linear models).
        breakpoints: per partition its ``K_p - 2`` interior knots in the normalised input,
            or None: uniform knots (what the deterministic search uses; the GA of
            :mod:`problems.quadrotor.greybox_ga` places them).
    """

    knots: int | tuple[int, ...]
    consequent_order: int
    breakpoints: tuple[tuple[float, ...], ...] | None = None

    def partition_breakpoints(self, n_partitions: int) -> list[np.ndarray]:
        """``n_partitions`` arrays of interior knots (uniform ones when none are given)."""
        if self.breakpoints is not None:
            if len(self.breakpoints) != n_partitions:
                raise ValueError(
                    f"breakpoints must hold one tuple per partition ({n_partitions}); got "
                    f"{len(self.breakpoints)}"
                )
            return [np.asarray(b, dtype=np.float64) for b in self.breakpoints]
        ks = (self.knots,) * n_partitions if isinstance(self.knots, int) else self.knots
        return [uniform_breakpoints(int(k)) for k in ks]

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "family": "bspline4",
            "knots": self.knots if isinstance(self.knots, int) else list(self.knots),
            "consequent_order": self.consequent_order,
            "entries": "full",
        }
        if self.breakpoints is not None:
            d["breakpoints"] = [list(b) for b in self.breakpoints]
        return d


#: The correction classes the cross-validation chooses from.
DEFAULT_CORRECTIONS = (CorrectionClass(2, 0), CorrectionClass(2, 1), CorrectionClass(3, 1))
#: The correction's candidate strengths (dimensionless, as the generalising method's); the
#: rigid body alone (``inf``) is always a candidate too.
GREYBOX_LAMBDAS = tuple(10.0**k for k in range(-7, 3))
#: Cross-validation errors closer than this fraction of the torques' mean square are a tie.
ROUNDING_FLOOR = 1e-20
#: Samples per chunk of the final fit's normal equations.
CHUNK_SAMPLES = 20_000


class GreyBoxModel:
    """``D(q) = W^T I W + D_f(q)``; quacks like
    :class:`~problems.quadrotor.fuzzy.FuzzyInertiaModel` for the assessment.

    Args:
        tensor: ``(3, 3)`` the rigid part's body tensor [kg m^2].
        correction: the fuzzy correction, or None (the rigid body alone).
        provenance: free JSON-able metadata.
    """

    FORMAT = "fuzzygenetic.GreyBoxModel/1"

    def __init__(
        self,
        tensor: np.ndarray,
        correction: FuzzyInertiaModel | None,
        provenance: dict | None = None,
    ) -> None:
        self.tensor = np.asarray(tensor, dtype=np.float64)
        if self.tensor.shape != (3, 3):
            raise ValueError(f"tensor must have shape (3, 3); got {self.tensor.shape}")
        self.correction = correction
        self.provenance = dict(provenance or {})

    @property
    def n_linear(self) -> int:
        """Linear parameters: the six tensor entries and the correction's consequents."""
        return 6 + (self.correction.n_linear if self.correction is not None else 0)

    def inertia_matrix(self, q: np.ndarray) -> np.ndarray:
        """``(N, 3, 3)``."""
        D = body_inertia_matrix(q, self.tensor)
        return D if self.correction is None else D + self.correction.inertia_matrix(q)

    def inertia_matrix_gradient(self, q: np.ndarray) -> np.ndarray:
        """``(N, 3, 3, 3)`` indexed ``[n, i, j, k] = dD_ij / dq_k``."""
        dD = body_inertia_matrix_gradient(q, self.tensor)
        return dD if self.correction is None else dD + self.correction.inertia_matrix_gradient(q)

    def rigid_torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The rigid part's torques ``(N, 3)``."""
        q, dq, ddq = motion_states(q, dq, ddq)
        return euler_lagrange_torques(
            body_inertia_matrix(q, self.tensor),
            body_inertia_matrix_gradient(q, self.tensor),
            dq,
            ddq,
        )

    def correction_torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The correction's torques ``(N, 3)`` (zeros without one)."""
        q, dq, ddq = motion_states(q, dq, ddq)
        if self.correction is None:
            return np.zeros_like(q)
        return self.correction.torque(q, dq, ddq)

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Generalised torques ``(N, 3)``."""
        return self.rigid_torque(q, dq, ddq) + self.correction_torque(q, dq, ddq)

    def steep_transitions(self, width: float, q: np.ndarray | None = None) -> list[dict[str, Any]]:
        """The correction's too narrow membership transitions (none without one;
        :meth:`FuzzyInertiaModel.steep_transitions`)."""
        return [] if self.correction is None else self.correction.steep_transitions(width, q=q)

    def structure_summary(self) -> dict[str, dict[str, Any]]:
        """The correction's memberships per entry (empty without one)."""
        return self.correction.structure_summary() if self.correction is not None else {}

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": self.FORMAT,
            "tensor": tensor_dict(self.tensor),
            "correction": self.correction.to_dict() if self.correction is not None else None,
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> GreyBoxModel:
        tensor = read_tensor_document(d, cls.FORMAT)
        corr = d.get("correction")
        correction = None if corr is None else FuzzyInertiaModel.from_dict(corr, "correction")
        return cls(tensor, correction, d.get("provenance"))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, atomically."""
        return save_document(self.to_dict(), path)


@dataclass(frozen=True)
class GreyBoxScore:
    """One candidate: its correction class (None: the rigid body alone), strength (``inf``
    without a correction) and blocked cross-validation MSE [N^2 m^2]."""

    correction: CorrectionClass | None
    regularisation: float
    cv_mse: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "correction": self.correction.to_dict() if self.correction is not None else None,
            "regularisation": None if math.isinf(self.regularisation) else self.regularisation,
            "cv_mse": self.cv_mse,
        }


@dataclass(frozen=True)
class GreyBoxFit:
    """The result of :func:`fit_greybox`.

    Attributes:
        model: the fitted grey-box (on every training sample).
        best: the chosen candidate.
        rigid: the rigid-body-alone candidate's score (its cross-validation MSE).
        trials: every candidate scored, in the order tried.
        correction_share: RMS of the correction's training torques over the RMS of the
            model's training torques (0 without a correction).
        holdout: the cross-validation split.
        n_scored: samples the cross-validation used (an evenly spread subset of long logs).
    """

    model: GreyBoxModel
    best: GreyBoxScore
    rigid: GreyBoxScore
    trials: tuple[GreyBoxScore, ...]
    correction_share: float
    holdout: HoldoutSplit
    n_scored: int

    @property
    def rigid_over_best(self) -> float:
        """How many times the rigid body alone's cross-validation MSE exceeds the chosen one's
        (1: the data see no need for a correction)."""
        return self.rigid.cv_mse / self.best.cv_mse if self.best.cv_mse > 0 else 1.0

    def verdict(self) -> str:
        """One line for the user: does this vehicle need the fuzzy model?"""
        share = f"{100 * self.correction_share:.3g} %"
        if self.best.correction is None:
            return (
                "the cross-validation chose the rigid body alone: the vehicle needs no fuzzy "
                "correction (a constant body tensor predicts the held-out blocks best)"
            )
        return (
            f"the fuzzy correction carries {share} of the training torque (RMS); the rigid body "
            f"alone predicts the held-out blocks with {self.rigid_over_best:.3g}x the chosen "
            "model's mean squared error"
            + (
                ": the vehicle is not a rigid body, the fuzzy model is worth it"
                if self.rigid_over_best > 1.5
                else ": close to a rigid body, the correction adds little"
            )
        )

    def summary(self) -> dict[str, Any]:
        """JSON-able."""
        return {
            "name": "greybox",
            "tensor": tensor_dict(self.model.tensor),
            "chosen": self.best.to_dict(),
            "rigid_cv_mse": self.rigid.cv_mse,
            "rigid_over_chosen_cv": self.rigid_over_best,
            "correction_share": self.correction_share,
            "verdict": self.verdict(),
            "holdout": self.holdout.to_dict(),
            "n_scored": self.n_scored,
            "trials": [t.to_dict() for t in self.trials],
        }


def _folds(holdout: HoldoutSplit, t: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(held, excluded)`` sample indices per fold: the cross-validation's folds, or one
    fold for a single hold-out split (its selection part, and everything not in its fit part).
    """
    if holdout.cross_validation:
        return holdout.fold_indices(t)
    fit, held = holdout.indices(t)
    return [(held, np.setdiff1d(np.arange(t.shape[0]), fit))]


def _rows(samples: np.ndarray, n: int) -> np.ndarray:
    """Regression rows (component-major) of sample indices."""
    return np.concatenate([samples, samples + n, samples + 2 * n])


def rigid_matrix(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """``(3N, 6)`` rigid-body columns in the regression's row order."""
    return tensor_torque_basis(q, dq, ddq).transpose(1, 0, 2).reshape(-1, 6)


def _correction_data(
    q, dq, ddq, tau, cls: CorrectionClass, ranges: np.ndarray
) -> tuple[TrainingData, list[np.ndarray]]:
    data = TrainingData(
        q, dq, ddq, tau, memberships=cls.knots, entries=FULL_ENTRIES, ranges=ranges,
        family="bspline4", consequent_order=cls.consequent_order, predict_only=True,
    )  # fmt: skip
    return data, cls.partition_breakpoints(data.n_partitions)


def _solve(G: np.ndarray, b: np.ndarray, weight: float) -> np.ndarray:
    """``(G + weight D)^-1 b`` with ``D = diag(0_6, 1, ..., 1)`` (least squares if singular)."""
    H = G.copy()
    idx = np.arange(6, H.shape[0])
    H[idx, idx] += weight
    try:
        return scipy.linalg.cho_solve(scipy.linalg.cho_factor(H, check_finite=False), b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(H, b, rcond=None)[0]


def _cv_scores(
    A: np.ndarray, y: np.ndarray, folds, n: int, lambdas, all_scores: bool = True
) -> np.ndarray:
    """Cross-validation MSE per strength (``len(lambdas)``) by the generalising method's
    blocked cross-validation (:func:`~problems.quadrotor.solve.choose_lambda_cv`), the rigid
    columns unpenalised: ``S = diag(0_6, r 1)`` with ``r`` the correction columns' mean
    squared entry over all of ``A``'s, so that ``lambda`` is relative to the correction's
    scale (``A`` of six columns: the rigid body alone, unpenalised, ``lambdas`` ignored).
    Mean over the held-out rows (a single split holds out only its selection part). With
    ``all_scores=False`` only the lowest score is computed exactly (the others may be NaN:
    the pruned search of :func:`choose_lambda_cv`, bit-identical at its choice)."""
    P = A.shape[1]
    S = np.zeros((P, P))
    if P > 6:
        idx = np.arange(6, P)
        S[idx, idx] = column_scale(A[:, 6:]) / column_scale(A)
    else:
        lambdas = (1.0,)
    row_folds = [(_rows(held, n), _rows(excluded, n)) for held, excluded in folds]
    scores = choose_lambda_cv(A, y, S, lambdas, row_folds, all_scores=all_scores)[1]
    return scores * A.shape[0] / sum(h.size for h, _ in row_folds)


def fit_greybox(
    train: Any,
    *,
    corrections: tuple[CorrectionClass, ...] = DEFAULT_CORRECTIONS,
    lambdas: tuple[float, ...] = GREYBOX_LAMBDAS,
    holdout: HoldoutSplit | None = None,
    evaluation_samples: int | None = 3000,
    source: str | None = None,
) -> GreyBoxFit:
    """Fit the grey-box (module docstring).

    Args:
        train: a data-set table (:mod:`problems.quadrotor.physics.data`).
        corrections: the correction classes to choose from.
        lambdas: the correction's candidate strengths (positive); the rigid body alone is
            always a candidate.
        holdout: the hold-out (default :class:`HoldoutSplit`'s 8-block cross-validation; a
            single split scores the candidates on its selection part).
        evaluation_samples: score candidates on an evenly spread subset of at most this many
            samples (None: every sample); the final fit uses every sample.
        source: recorded in the model's provenance.

    Raises:
        ValueError: a bad option (named), or a split that leaves a part empty.
    """
    holdout = HoldoutSplit() if holdout is None else holdout
    if not isinstance(holdout, HoldoutSplit):
        raise ValueError(f"holdout must be a HoldoutSplit; got {holdout!r}")
    lambdas = tuple(float(v) for v in lambdas)
    if not lambdas or not all(math.isfinite(v) and v > 0 for v in lambdas):
        raise ValueError(f"lambdas must be positive finite numbers; got {lambdas!r}")
    if not corrections or not all(isinstance(c, CorrectionClass) for c in corrections):
        raise ValueError(f"corrections must be CorrectionClass values; got {corrections!r}")
    scoring = GreyBoxScoring.build(train, holdout=holdout, evaluation_samples=evaluation_samples)
    rigid = scoring.rigid()
    trials, best = [rigid], rigid
    for cls in corrections:
        # no delivered model with a membership transition the data do not constrain (issue 29
        # item 4): a class whose knots leave an interval with less than MIN_INTERVAL_SHARE of
        # the samples is not a candidate
        if scoring.unsupported(cls):
            continue
        for score in scoring.score(cls, lambdas):  # strongest first: ties keep it
            trials.append(score)
            if score.cv_mse < best.cv_mse - scoring.floor:
                best = score
    model = scoring.refit(best, source)
    q, dq, ddq = scoring.q, scoring.dq, scoring.ddq
    predicted = model.torque(q, dq, ddq)
    share = float(
        np.linalg.norm(model.correction_torque(q, dq, ddq)) / max(np.linalg.norm(predicted), 1e-300)
    )
    return GreyBoxFit(model, best, rigid, tuple(trials), share, holdout, scoring.n)


@dataclass(frozen=True, eq=False)
class GreyBoxScoring:
    """The blocked cross-validation of grey-box candidates on one training set (what
    :func:`fit_greybox` and the GA of :mod:`problems.quadrotor.greybox_ga` score with);
    build with :meth:`build`. Arrays only: picklable.

    Attributes:
        q, dq, ddq, tau: ``(N, 3)`` every training sample.
        ranges: ``(3, 2)`` the correction's normalisation ranges (the training range).
        sub: ``(n,)`` the scored samples (an evenly spread subset of long logs).
        folds: ``(held, excluded)`` sample indices of the subset per fold.
        y: ``(3n,)`` the subset's torques, component-major.
        A_r: ``(3n, 6)`` the subset's rigid-body columns.
        floor: cross-validation errors closer than this are a tie (:data:`ROUNDING_FLOOR`
            of the torques' mean square).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    ranges: np.ndarray
    sub: np.ndarray
    folds: list
    y: np.ndarray
    A_r: np.ndarray
    floor: float

    @classmethod
    def build(
        cls, train: Any, *, holdout: HoldoutSplit, evaluation_samples: int | None
    ) -> GreyBoxScoring:
        """The scoring of ``train`` (a data-set table) by ``holdout`` on at most
        ``evaluation_samples`` samples (None: every one)."""
        t, q, dq, ddq, tau = dataset_arrays(train)
        ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
        sub = (
            np.arange(len(t))
            if evaluation_samples is None
            else evaluation_subset(t, q, int(evaluation_samples))
        )
        y = tau[sub].T.reshape(-1)
        # a candidate must beat the best by more than rounding: on noise-free rigid data every
        # held-out error is ~1e-26 of the torques' mean square, and their order means nothing
        floor = ROUNDING_FLOOR * float(np.mean(y**2))
        A_r = rigid_matrix(q[sub], dq[sub], ddq[sub])
        return cls(q, dq, ddq, tau, ranges, sub, _folds(holdout, t[sub]), y, A_r, floor)

    @property
    def n(self) -> int:
        """Scored samples."""
        return int(self.sub.shape[0])

    def rigid(self) -> GreyBoxScore:
        """The rigid body alone's score."""
        return GreyBoxScore(None, math.inf, float(self.cv_scores(self.A_r, ())[0]))

    def unsupported(self, cls: CorrectionClass) -> str:
        """``""``, or why the knots of ``cls`` are not supported by every training sample
        (:func:`~problems.quadrotor.fuzzy.support.unsupported_interval`). The partitions and
        their sorted inputs do not depend on the class: built once (the GA asks per genome)."""
        regression = self._support_regression
        return regression.unsupported_interval(
            cls.partition_breakpoints(len(regression.partitions))
        )

    @functools.cached_property
    def _support_regression(self):
        return _correction_data(
            self.q, self.dq, self.ddq, self.tau, DEFAULT_CORRECTIONS[0], self.ranges
        )[0].regression

    def __getstate__(self) -> dict[str, Any]:
        # the support cache holds every sample's inputs: rebuilt where it is used, not shipped
        state = dict(self.__dict__)
        state.pop("_support_regression", None)
        return state

    def _shape_data(self, cls: CorrectionClass) -> TrainingData:
        s = self.sub[:2]  # the layout depends on the class only
        return _correction_data(self.q[s], self.dq[s], self.ddq[s], self.tau[s], cls, self.ranges)[
            0
        ]

    def n_partitions(self, cls: CorrectionClass) -> int:
        """Partitions of the correction ``cls`` (every entry on phi and on theta)."""
        return self._shape_data(cls).n_partitions

    def n_correction(self, cls: CorrectionClass) -> int:
        """Consequents of the correction ``cls``."""
        return int(self._shape_data(cls).regression.n_linear)

    def correction_matrix(self, cls: CorrectionClass) -> np.ndarray:
        """``(3n, 6 + P)``: the subset's rigid columns and those of the correction ``cls``."""
        s = self.sub
        data, bs = _correction_data(
            self.q[s], self.dq[s], self.ddq[s], self.tau[s], cls, self.ranges
        )
        return np.hstack([self.A_r, data.matrix(bs)])

    def cv_scores(self, A: np.ndarray, lambdas, all_scores: bool = True) -> np.ndarray:
        """Cross-validation MSE of the columns ``A`` per strength (:func:`_cv_scores`)."""
        return _cv_scores(A, self.y, self.folds, self.n, lambdas, all_scores)

    def score(self, cls: CorrectionClass, lambdas, all_scores: bool = True) -> list[GreyBoxScore]:
        """``cls`` scored at each strength, strongest first (``all_scores=False``: only the
        best exactly, the others may be NaN)."""
        strengths = sorted((float(v) for v in lambdas), reverse=True)
        scores = self.cv_scores(self.correction_matrix(cls), strengths, all_scores)
        return [
            GreyBoxScore(cls, lam, float(cv)) for lam, cv in zip(strengths, scores, strict=True)
        ]

    def refit(self, best: GreyBoxScore, source: str | None) -> GreyBoxModel:
        """The candidate ``best`` fitted on every training sample."""
        return refit_candidate(self.q, self.dq, self.ddq, self.tau, best, self.ranges, source)


def refit_candidate(
    q, dq, ddq, tau, best: GreyBoxScore, ranges: np.ndarray, source: str | None = None
) -> GreyBoxModel:
    """The candidate ``best`` fitted on every sample (normal equations accumulated in chunks):
    the fit :func:`fit_greybox` delivers once its cross-validation has chosen.

    Args:
        q, dq, ddq, tau: ``(N, 3)`` the training samples.
        best: the candidate (its ``cv_mse`` is not used).
        ranges: ``(3, 2)`` the correction's input normalisation ``[lo, hi]`` per angle.
        source: recorded in the model's provenance.
    """
    prov = {"method": "greybox", "data_source": source, **best.to_dict(), "n_samples": len(q)}
    if best.correction is None:  # the white-box's least squares (QR: no squared condition)
        fit = fit_rigid_body_arrays(q, dq, ddq, tau, physical=False)
        return GreyBoxModel(fit.model.tensor, None, prov)
    G = b = None
    sq, size, regression, bs = 0.0, 0, None, None
    for lo in range(0, len(q), CHUNK_SAMPLES):
        part = slice(lo, lo + CHUNK_SAMPLES)
        data, bs = _correction_data(
            q[part], dq[part], ddq[part], tau[part], best.correction, ranges
        )
        A_f = data.matrix(bs)
        sq += float(np.einsum("ij,ij->", A_f, A_f))
        size += A_f.size
        regression = data.regression
        A = np.hstack([rigid_matrix(q[part], dq[part], ddq[part]), A_f])
        yc = tau[part].T.reshape(-1)
        G = A.T @ A if G is None else G + A.T @ A
        b = A.T @ yc if b is None else b + A.T @ yc
    x = _solve(G, b, 3 * len(q) * (sq / size) * best.regularisation)
    correction = FuzzyInertiaModel.from_regression(regression, bs, x[6:], {"role": "correction"})
    return GreyBoxModel(tensor_from_entries(x[:6]), correction, prov)
