"""How much a trajectory tells the identification: information criteria at reference partitions.

The identification fits ``tau = A(b) c`` (:mod:`problems.quadrotor.fuzzy.regression`), so the
trajectory decides ``A``. At *reference partitions* (uniform breakpoints, the paper's five
memberships per partition, its 172-parameter structure, inputs normalised to the trajectory's
range given: the admissible angle box of the design's limits, or the trajectory's own range as
the identification normalises) two criteria judge it:

``d_criterion`` (D-optimality, minimised)
    ``-log det(A^T A / M + lambda s L^T L) / P``: minus the mean log eigenvalue of the
    regularised normal matrix of the identification's linear step
    (:mod:`problems.quadrotor.solve.regularisation`: ``M`` rows, ``P`` parameters, ``s`` the mean
    squared entry of ``A``, ``L`` the smoothness penalty). ``det`` of the inverse is the volume
    of the parameters' confidence ellipsoid (for white torque noise), so a lower value is a
    smaller ellipsoid; the penalty keeps it finite when ``A`` is rank deficient, and dividing by
    ``P`` makes it a per-parameter value.
``log10_cond`` (minimised)
    ``log10`` of the condition number ``sigma_max / sigma_min`` of ``A`` itself (unregularised),
    capped at ``log10(1 / eps)`` (about 15.65) for a numerically singular ``A``.

``rank`` is the numerical rank of ``A`` (NumPy's default tolerance ``sigma_max max(M, P) eps``).

The reference model class (:class:`ReferenceClass`) is the paper's by default (Zadeh, 5
memberships, 172 parameters); :data:`REFERENCE_CLASSES` ``"smooth"`` is the class the default
identification (``experiments.identify --method smooth-ga``) fits on noisy flights: cubic
B-splines with 2 knots (4 memberships per input, no interior knot), every entry of D on phi and
theta, local linear consequents (288 parameters), the class search's choice on the noisy cases
(docs/identification.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from problems.quadrotor.fuzzy import (
    FULL_ENTRIES,
    PAPER_ENTRIES,
    ZADEH,
    Entry,
    MembershipFamily,
    TorqueRegression,
    check_memberships,
    entries_spec,
    parse_family,
    uniform_breakpoints,
)
from problems.quadrotor.solve import column_scale, penalty_matrix

__all__ = [
    "REFERENCE_MEMBERSHIPS",
    "REFERENCE_LAMBDA",
    "MAX_LOG10_COND",
    "ReferenceClass",
    "REFERENCE_CLASSES",
    "Information",
    "reference_matrix",
    "reference_penalty",
    "reference_normal",
    "information",
]

#: Memberships per partition of the reference partitions (the paper's).
REFERENCE_MEMBERSHIPS = 5
#: The dimensionless strength of the smoothness penalty in the D-criterion.
REFERENCE_LAMBDA = 1e-4
#: ``log10_cond`` of a numerically singular matrix.
MAX_LOG10_COND = float(-np.log10(np.finfo(np.float64).eps))


@dataclass(frozen=True)
class Information:
    """The criteria of one trajectory (module docstring).

    Attributes:
        d_criterion: minus the mean log eigenvalue of the regularised normal matrix.
        log10_cond: log10 of the condition number of ``A``.
        rank: numerical rank of ``A``.
        n_linear: P, its number of columns.
    """

    d_criterion: float
    log10_cond: float
    rank: int
    n_linear: int

    @property
    def full_rank(self) -> bool:
        return self.rank == self.n_linear

    def to_dict(self) -> dict:
        return {
            "d_criterion": self.d_criterion,
            "log10_cond": self.log10_cond,
            "condition_number": float(10.0**self.log10_cond),
            "rank": self.rank,
            "n_linear": self.n_linear,
        }


def reference_matrix(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    memberships: int = REFERENCE_MEMBERSHIPS,
    entries: Sequence[Entry] = PAPER_ENTRIES,
    ranges: np.ndarray | None = None,
    family: MembershipFamily | str = ZADEH,
    consequent_order: int = 1,
) -> np.ndarray:
    """``A`` ``(3N, P)`` of a trajectory at uniform partitions.

    Args:
        q, dq, ddq: ``(N, 3)`` the trajectory.
        memberships: K per partition (knots, for a B-spline family).
        entries: the model structure.
        ranges: ``(3, 2)`` the normalisation ``[lo, hi]`` per angle; None: the trajectory's own
            range (as the identification does).
        family, consequent_order: the membership family and the consequents (1: local linear).
    """
    regression = TorqueRegression(
        q, dq, ddq, memberships, entries, ranges, family=family, consequent_order=consequent_order
    )
    breakpoints = [uniform_breakpoints(memberships)] * len(regression.partitions)
    return regression.matrix(breakpoints)


def reference_penalty(
    memberships: int = REFERENCE_MEMBERSHIPS,
    entries: Sequence[Entry] = PAPER_ENTRIES,
    family: MembershipFamily | str = ZADEH,
    consequent_order: int = 1,
) -> np.ndarray:
    """The smoothness penalty ``L`` of the reference structure."""
    return penalty_matrix("smooth", entries, memberships, family, consequent_order)


@dataclass(frozen=True)
class ReferenceClass:
    """The model class a trajectory is judged in: uniform knots of one membership family.

    Attributes:
        family: the membership family (a name such as ``"zadeh"``, ``"bspline4"``).
        knots: K per partition (the paper's memberships; a B-spline's knots).
        entries: the entry structure.
        consequent_order: 1 (local linear) or 0 (constants).
    """

    family: str = "zadeh"
    knots: int = REFERENCE_MEMBERSHIPS
    entries: tuple[Entry, ...] = PAPER_ENTRIES
    consequent_order: int = 1
    _family: MembershipFamily = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_family", parse_family(self.family))
        object.__setattr__(self, "family", self._family.spec)
        object.__setattr__(self, "knots", check_memberships(self.knots))
        object.__setattr__(self, "entries", tuple(self.entries))

    def matrix(
        self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, ranges: np.ndarray | None = None
    ) -> np.ndarray:
        """``A`` ``(3N, P)`` of ``(q, dq, ddq)`` (:func:`reference_matrix`)."""
        return reference_matrix(
            q, dq, ddq, self.knots, self.entries, ranges, self._family, self.consequent_order
        )

    def penalty(self) -> np.ndarray:
        """The smoothness penalty ``L`` ``(R, P)``."""
        return reference_penalty(self.knots, self.entries, self._family, self.consequent_order)

    def to_dict(self) -> dict:
        return {
            "family": self.family,
            "knots": self.knots,
            "entries": entries_spec(self.entries),
            "consequent_order": self.consequent_order,
        }


#: Named reference classes: the paper's (default), the class search's (``"smooth"``) and the
#: benchmark's uniform + least-squares baseline's (``"bspline-ls"``: cubic B-splines, 2 knots,
#: every entry on phi and theta, constant consequents, 96 parameters).
REFERENCE_CLASSES = {
    "paper": ReferenceClass(),
    "smooth": ReferenceClass("bspline4", 2, FULL_ENTRIES, 1),
    "bspline-ls": ReferenceClass("bspline4", 2, FULL_ENTRIES, 0),
}


def reference_normal(
    A: np.ndarray,
    penalty: np.ndarray,
    lam: float = REFERENCE_LAMBDA,
    gram: np.ndarray | None = None,
    penalty_gram: np.ndarray | None = None,
) -> np.ndarray:
    """``A^T A / M + lambda s L^T L``: the regularised normal matrix of the identification's linear
    step for ``A`` ``(M, P)`` (``s`` its mean squared entry) with penalty ``L`` ``(R, P)``
    (``gram``: ``A^T A``, ``penalty_gram``: ``L^T L``, if already computed)."""
    gram = A.T @ A if gram is None else gram
    S = penalty.T @ penalty if penalty_gram is None else penalty_gram
    return gram / A.shape[0] + lam * column_scale(A) * S


def information(A: np.ndarray, penalty: np.ndarray, lam: float = REFERENCE_LAMBDA) -> Information:
    """The criteria of a regression matrix ``A`` ``(M, P)`` with penalty ``L`` ``(R, P)``."""
    A = np.asarray(A, dtype=np.float64)
    m, p = A.shape
    sv = scipy.linalg.svdvals(A)
    tol = sv[0] * max(m, p) * np.finfo(np.float64).eps
    rank = int(np.count_nonzero(sv > tol))
    smallest = sv[-1] if sv.shape[0] == p else 0.0
    if sv[0] == 0.0:
        log10_cond = MAX_LOG10_COND
    else:
        log10_cond = float(min(np.log10(sv[0] / max(smallest, 1e-300)), MAX_LOG10_COND))
    normal = reference_normal(A, penalty, lam)
    try:
        factor = scipy.linalg.cholesky(normal, lower=True)
        log_det = 2.0 * float(np.sum(np.log(np.diag(factor))))
    except np.linalg.LinAlgError:  # singular even with the penalty: no information at all
        log_det = -np.inf
    return Information(-log_det / p, log10_cond, rank, p)
