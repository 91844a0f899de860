"""The design criterion in the grey-box's class: its expected prediction error on representative flights.

``experiments.identify``'s default method is the grey-box of :mod:`problems.quadrotor.greybox`:
the six entries of a constant body tensor, unpenalised, plus a cubic B-spline correction of
every entry of D on (phi, theta) whose consequents ``c`` are ridge-penalised toward zero,

    x = (p, c) = H^-1 A^T y,   H = A^T A + w diag(0_6, 1, ..., 1),   w = M s_f lambda,

``A = [A_r, A_f]`` ``(M, 6 + P_f)`` the candidate's rigid and correction columns (``M = 3 N``
rows, the correction's inputs normalised to the candidate's own angle range), ``s_f`` the mean
squared entry of ``A_f``. The fit is linear in the torques, so on a representative flight with
regression matrix ``X`` and exact torques ``t`` (:class:`~problems.excitation.prediction.
RepresentativeFlights`, never the test flights) its expected squared error under white training
noise of standard deviation ``sigma`` is exactly

    E ||X x - t||^2 = ||X H^-1 A^T y0 - t||^2 + sigma^2 trace(H^-1 A^T A H^-1 X^T X),

``y0`` the candidate's exact torques: the bias (zero for a rigid vehicle, whose true correction
is zero: the ridge pulls toward the truth) plus the variance, which for the six unpenalised
tensor entries is ``sigma^2 trace((A_r^T A_r)^-1 X_r^T X_r)`` without a correction (the
I-optimality of the rigid body on the flights). The noise is the benchmark's and the
identification cases' convention, ``sigma = noise * RMS(y0)``: a fraction of the candidate's
own torque RMS, so the amplitude of a flight alone does not lower the variance (``A`` and
``sigma`` scale together); what lowers it is how the candidate's regressors span the
directions the flights need.

The grey-box's cross-validation chooses the correction (or none) from the data, and at 1 %
noise on a rigid vehicle it chooses differently from one noise draw to the next (measured on the
flyable baselines: the rigid body alone, the (2, 1) and (3, 1) classes at strengths 10-100).
The criterion therefore averages over the *candidates* (:data:`DESIGN_CANDIDATES`: the rigid
body alone and every default correction class at the representative strength
:data:`DESIGN_LAMBDA`): ``log10_greybox_error`` is the mean over candidates and flights of
``log10`` of the flight's relative expected error ``sqrt(E ||X x - t||^2) / ||t||`` (a
geometric mean, as the benchmark's statistic is a median of per-flight relative errors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from problems.excitation.information import ReferenceClass
from problems.excitation.prediction import FAILED_LOG10_ERROR, RepresentativeFlights
from problems.quadrotor.fuzzy import FULL_ENTRIES, stack_torques
from problems.quadrotor.greybox import DEFAULT_CORRECTIONS, CorrectionClass, rigid_matrix
from problems.quadrotor.physics import QuadrotorParams, inverse_dynamics
from problems.quadrotor.solve import column_scale

__all__ = [
    "DESIGN_LAMBDA",
    "DESIGN_CANDIDATES",
    "CLASS_CANDIDATES",
    "GreyBoxCandidate",
    "FlightErrors",
    "greybox_expected_errors",
    "greybox_error",
]

#: The correction's representative strength (the grey-box's dimensionless ``lambda``): the
#: cross-validation's typical choice at 1 % noise on the flyable baselines.
DESIGN_LAMBDA = 10.0


@dataclass(frozen=True)
class GreyBoxCandidate:
    """One grey-box fit: a correction class at a strength, or the rigid body alone
    (``correction`` None, ``regularisation`` inf)."""

    correction: CorrectionClass | None
    regularisation: float = math.inf

    def __post_init__(self) -> None:
        lam = self.regularisation
        if self.correction is None and not math.isinf(lam):
            raise ValueError(f"the rigid body alone has regularisation inf; got {lam!r}")
        if self.correction is not None and not (math.isfinite(lam) and lam > 0):
            raise ValueError(f"regularisation must be a positive finite number; got {lam!r}")

    def reference(self) -> ReferenceClass | None:
        """The correction's columns as a reference class (None without a correction)."""
        c = self.correction
        return (
            None
            if c is None
            else ReferenceClass("bspline4", c.knots, FULL_ENTRIES, c.consequent_order)
        )


#: The candidates the criterion averages over: the rigid body alone, every default correction
#: class at :data:`DESIGN_LAMBDA`.
DESIGN_CANDIDATES = (GreyBoxCandidate(None),) + tuple(
    GreyBoxCandidate(c, DESIGN_LAMBDA) for c in DEFAULT_CORRECTIONS
)

#: The design's model classes of this criterion -> their candidates: ``"greybox"`` (the
#: cross-validation's candidates, :data:`DESIGN_CANDIDATES`) and ``"rigid-body"`` (the six tensor
#: entries alone: the white-box, and the grey-box's candidate without a correction).
CLASS_CANDIDATES = {"greybox": DESIGN_CANDIDATES, "rigid-body": DESIGN_CANDIDATES[:1]}


@dataclass(frozen=True)
class FlightErrors:
    """The expected squared errors of one candidate's fit, per representative flight.

    Attributes:
        bias: ``(F,)`` ``||X x0 - t||^2``, ``x0`` the fit on the exact torques.
        variance: ``(F,)`` ``sigma^2 trace(H^-1 A^T A H^-1 X^T X)``.
        norm: ``(F,)`` ``||t||^2``.
    """

    bias: np.ndarray
    variance: np.ndarray
    norm: np.ndarray

    def relative(self) -> np.ndarray:
        """``(F,)`` ``sqrt((bias + variance) / norm)``."""
        return np.sqrt((self.bias + self.variance) / self.norm)


def _matrix(candidate: GreyBoxCandidate, q, dq, ddq, ranges) -> np.ndarray:
    A = rigid_matrix(q, dq, ddq)
    ref = candidate.reference()
    return A if ref is None else np.hstack([A, ref.matrix(q, dq, ddq, ranges)])


def greybox_expected_errors(
    motion: tuple[np.ndarray, np.ndarray, np.ndarray],
    flights: RepresentativeFlights,
    params: QuadrotorParams,
    noise: float,
    candidate: GreyBoxCandidate,
) -> FlightErrors:
    """The expected errors (module docstring) of ``candidate`` fitted on the candidate flight
    ``motion = (q, dq, ddq)`` (each ``(N, 3)``) with training noise ``noise`` (a fraction of its
    torque RMS), on each of ``flights``.

    Raises:
        ValueError: an angle that does not move (an empty range), or no information (``H``
            singular: the rigid columns rank deficient).
    """
    q, dq, ddq = motion
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    A = _matrix(candidate, q, dq, ddq, ranges)
    y = stack_torques(inverse_dynamics(q, dq, ddq, params))
    G = A.T @ A
    H = G.copy()
    if candidate.correction is not None:
        idx = np.arange(6, A.shape[1])
        H[idx, idx] += A.shape[0] * column_scale(A[:, 6:]) * candidate.regularisation
    try:
        factor = scipy.linalg.cho_factor(H, check_finite=False)
    except np.linalg.LinAlgError:
        raise ValueError("the candidate's rigid-body columns are rank deficient") from None
    x = scipy.linalg.cho_solve(factor, A.T @ y, check_finite=False)
    spread = scipy.linalg.cho_solve(factor, G, check_finite=False)  # H^-1 G
    # H^-1 G H^-1 (symmetric): the estimate's covariance over sigma^2
    cov = scipy.linalg.cho_solve(factor, spread.T, check_finite=False)
    sigma2 = noise * noise * float(np.mean(y * y))
    bias, variance, norm = [], [], []
    for _, fq, fdq, fddq in flights.motions:
        X = _matrix(candidate, fq, fdq, fddq, ranges)
        t = stack_torques(inverse_dynamics(fq, fdq, fddq, params))
        bias.append(float(np.sum((X @ x - t) ** 2)))
        variance.append(sigma2 * float(np.einsum("ij,ij->", X @ cov, X)))
        norm.append(float(t @ t))
    return FlightErrors(np.array(bias), np.array(variance), np.array(norm))


def greybox_error(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    flights: RepresentativeFlights,
    params: QuadrotorParams,
    noise: float,
    candidates: tuple[GreyBoxCandidate, ...] = DESIGN_CANDIDATES,
) -> float:
    """``log10_greybox_error`` of the candidate flight ``(q, dq, ddq)``: the mean over
    ``candidates`` and ``flights`` of ``log10`` of the relative expected error (module
    docstring); :data:`~problems.excitation.prediction.FAILED_LOG10_ERROR` when it has no
    information (an angle that does not move, rank-deficient rigid columns)."""
    if not candidates:
        raise ValueError("candidates: expected at least one grey-box candidate")
    logs = []
    for candidate in candidates:
        try:
            errors = greybox_expected_errors((q, dq, ddq), flights, params, noise, candidate)
        except ValueError:
            return FAILED_LOG10_ERROR
        logs.append(np.log10(np.maximum(errors.relative(), 1e-16)))
    value = float(np.mean(np.concatenate(logs)))
    return value if math.isfinite(value) else FAILED_LOG10_ERROR
