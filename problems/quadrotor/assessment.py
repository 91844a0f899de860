"""How an identified model is judged against independent truth (issue 9, item 3).

A small training error does not make a correct model: on ill-conditioned data many consequent
vectors fit the torques equally well while the identified inertia matrix ``D(q)`` is wrong away
from the training samples. On simulated data the truth is known, so a model is judged by

* its torques on a data set it was not fitted on (:func:`torque_errors`,
  :func:`relative_rms_torque_error`): the relative RMS error

      e_rel = sqrt(sum_{n,i} (tau_model_ni - tau_ni)^2) / sqrt(sum_{n,i} tau_ni^2),

  over all N samples and the 3 components, next to the mean square and the largest absolute
  error;
* its inertia matrix against the true ``J(q) = W^T I W`` (:func:`inertia_errors`) on a grid of
  the (phi, theta) plane (psi does not enter ``J``) restricted to the data's support
  (:func:`inertia_grid`): per entry the largest ``|D_ij - J_ij|``, divided by the scale of the
  matrix ``max_q max_ij |J_ij(q)|`` (so a 25 % error is "25 % of max |J|", as issue 9 states it)
  and, where the entry is not identically zero, by the entry's own ``max_q |J_ij(q)|``; and the
  smallest eigenvalue of ``D(q)`` over the grid: a model that is not positive definite where
  the data lie is not a physical inertia matrix.

A model is anything with ``torque(q, dq, ddq)`` (for the torque errors) or ``inertia_matrix(q)``
(for the inertia errors), such as :class:`problems.quadrotor.fuzzy.FuzzyInertiaModel`.

A fuzzy model is also checked for membership transitions steeper than its training samples can
constrain (:func:`steep_transitions`, :func:`steep_transition_warning`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from problems.quadrotor.fuzzy import STEEP_WIDTH
from problems.quadrotor.physics.data import dataset_arrays
from problems.quadrotor.physics.model import QuadrotorParams, inertia_matrix

__all__ = [
    "ENTRY_INDICES",
    "ZERO_ENTRY_FRACTION",
    "TorqueModel",
    "InertiaModel",
    "TorqueErrors",
    "torque_errors",
    "relative_rms_torque_error",
    "InertiaGrid",
    "inertia_grid",
    "InertiaErrors",
    "inertia_errors",
    "steep_transitions",
    "steep_transition_warning",
]

#: The six distinct entries of a symmetric 3 x 3 inertia matrix and their (row, column).
ENTRY_INDICES: dict[str, tuple[int, int]] = {
    "D11": (0, 0),
    "D12": (0, 1),
    "D13": (0, 2),
    "D22": (1, 1),
    "D23": (1, 2),
    "D33": (2, 2),
}

#: An entry whose largest true magnitude is below this fraction of the matrix scale counts as
#: identically zero (no error relative to itself is reported for it).
ZERO_ENTRY_FRACTION = 1e-9


class TorqueModel(Protocol):
    """Anything that predicts generalised torques ``(N, 3)`` from ``(N, 3)`` states."""

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray: ...


class InertiaModel(Protocol):
    """Anything that gives an inertia matrix ``(N, 3, 3)`` at attitudes ``(N, 3)``."""

    def inertia_matrix(self, q: np.ndarray) -> np.ndarray: ...


# --------------------------------------------------------------------------------------------
# torque errors
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TorqueErrors:
    """Torque errors of a model on a data set.

    Attributes:
        relative_rms: ``||tau_model - tau||_F / ||tau||_F`` over all samples and components.
        mse: mean of the squared errors over the ``3 N`` residuals [N^2 m^2].
        max_abs: largest absolute error [N m].
        n_samples: N.
    """

    relative_rms: float
    mse: float
    max_abs: float
    n_samples: int

    def to_dict(self) -> dict[str, float | int]:
        """JSON-able fields."""
        return {
            "relative_rms": self.relative_rms,
            "mse": self.mse,
            "max_abs": self.max_abs,
            "n_samples": self.n_samples,
        }


def torque_errors(model: TorqueModel, df: pd.DataFrame) -> TorqueErrors:
    """Torque errors of ``model`` on the data set ``df`` (columns of :mod:`~problems.quadrotor.physics.data`).

    Raises:
        ValueError: the model's torques do not have shape ``(N, 3)``, or every true torque is
            zero (no relative error is defined).
    """
    _, q, dq, ddq, tau = dataset_arrays(df)
    predicted = np.asarray(model.torque(q, dq, ddq), dtype=np.float64)
    if predicted.shape != tau.shape:
        raise ValueError(
            f"model.torque must return shape {tau.shape} (N, 3); got shape {predicted.shape}"
        )
    error = predicted - tau
    norm = float(np.linalg.norm(tau))
    if norm == 0.0:
        raise ValueError("the data set's torques are all zero: the relative error is undefined")
    return TorqueErrors(
        relative_rms=float(np.linalg.norm(error)) / norm,
        mse=float(np.mean(error**2)),
        max_abs=float(np.max(np.abs(error))),
        n_samples=int(tau.shape[0]),
    )


def relative_rms_torque_error(model: TorqueModel, df: pd.DataFrame) -> float:
    """``||tau_model - tau||_F / ||tau||_F`` on ``df`` (see :func:`torque_errors`)."""
    return torque_errors(model, df).relative_rms


# --------------------------------------------------------------------------------------------
# the (phi, theta) grid on the data's support
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)  # array fields: identity, not element-wise, equality
class InertiaGrid:
    """Points of a (phi, theta) grid over a data set's range that lie on the data's support.

    Attributes:
        phi: ``(n,)`` grid values of phi over the data's range [rad].
        theta: ``(n,)`` grid values of theta [rad].
        on_support: ``(n, n)`` bool, indexed ``[i_phi, i_theta]``: the grid point is kept.
        q: ``(M, 3)`` kept points (phi, theta, psi), psi at the middle of the data's range (it
            does not enter ``J``); ``M = on_support.sum()``, row-major over ``[i_phi, i_theta]``.
        radius: the support radius, in grid steps of the normalised coordinates.
    """

    phi: np.ndarray
    theta: np.ndarray
    on_support: np.ndarray
    q: np.ndarray
    radius: float

    @property
    def n_points(self) -> int:
        return int(self.q.shape[0])


def inertia_grid(df: pd.DataFrame, n: int = 41, radius: float = 1.0) -> InertiaGrid:
    """An ``n x n`` (phi, theta) grid over the data's range, restricted to the data's support.

    A grid point is kept if some data sample lies within ``radius`` grid steps of it, distances
    measured in coordinates normalised by the data's range (each of phi and theta mapped to
    [0, 1], one step = ``1 / (n - 1)``). The restriction matters: the paper trajectory is a
    curve in the (phi, theta) plane, so most of its bounding box holds no data and a model is
    not asked to be right there; a sum-of-sines excitation fills the box and keeps almost every
    point. A coordinate with zero range (constant in the data) is a single grid value.

    Args:
        df: a data set (columns of :mod:`problems.quadrotor.physics.data`), typically the training set.
        n: grid values per coordinate (>= 2).
        radius: support radius in grid steps (> 0); 1 keeps a band about two steps wide
            around a curve.

    Raises:
        ValueError: bad ``n`` or ``radius``.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n must be an integer >= 2 (grid values per coordinate); got {n!r}")
    if isinstance(radius, bool) or not isinstance(radius, int | float | np.integer | np.floating):
        raise ValueError(f"radius must be a positive number of grid steps; got {radius!r}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number of grid steps; got {radius!r}")
    _, q, _, _, _ = dataset_arrays(df)
    lo, hi = q.min(axis=0), q.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    axes = [np.linspace(lo[i], hi[i], n) if hi[i] > lo[i] else np.array([lo[i]]) for i in (0, 1)]
    phi, theta = axes
    grid = np.stack(np.meshgrid(phi, theta, indexing="ij"), axis=-1).reshape(-1, 2)
    tree = cKDTree((q[:, :2] - lo[:2]) / span[:2])
    distance, _ = tree.query((grid - lo[:2]) / span[:2], k=1)
    keep = distance <= radius / (n - 1) * (1 + 1e-9)
    psi_mid = 0.5 * (lo[2] + hi[2])
    points = np.column_stack([grid[keep], np.full(int(keep.sum()), psi_mid)])
    return InertiaGrid(
        phi=phi,
        theta=theta,
        on_support=keep.reshape(phi.size, theta.size),
        q=points,
        radius=float(radius),
    )


# --------------------------------------------------------------------------------------------
# inertia-matrix errors
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class InertiaErrors:
    """The identified ``D(q)`` against the true ``J(q)`` on an :class:`InertiaGrid`.

    Attributes:
        max_abs: entry name -> ``max_q |D_ij - J_ij|`` [kg m^2].
        scaled: entry name -> ``max_abs / scale``.
        relative: entry name -> ``max_abs / max_q |J_ij|``, or None for an entry that is
            identically zero in the truth (below :data:`ZERO_ENTRY_FRACTION` of the scale).
        scale: ``max_q max_ij |J_ij(q)|`` [kg m^2].
        worst_entry: the entry with the largest ``scaled`` error.
        worst_scaled: that error.
        min_eigenvalue: smallest eigenvalue of the symmetric part of ``D(q)`` over the grid.
        truth_min_eigenvalue: the same for ``J(q)`` (for reference).
        positive_definite: ``min_eigenvalue > 0``.
        n_points: grid points used.
    """

    max_abs: dict[str, float]
    scaled: dict[str, float]
    relative: dict[str, float | None]
    scale: float
    worst_entry: str
    worst_scaled: float
    min_eigenvalue: float
    truth_min_eigenvalue: float
    positive_definite: bool
    n_points: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able fields (plain floats, None for undefined relative errors)."""
        return {
            "max_abs": dict(self.max_abs),
            "scaled": dict(self.scaled),
            "relative": dict(self.relative),
            "scale": self.scale,
            "worst_entry": self.worst_entry,
            "worst_scaled": self.worst_scaled,
            "min_eigenvalue": self.min_eigenvalue,
            "truth_min_eigenvalue": self.truth_min_eigenvalue,
            "positive_definite": self.positive_definite,
            "n_points": self.n_points,
        }


def inertia_errors(
    model: InertiaModel, params: QuadrotorParams, grid: InertiaGrid
) -> InertiaErrors:
    """Compare ``model.inertia_matrix`` with the truth for ``params`` on ``grid``.

    Args:
        model: anything with ``inertia_matrix(q) -> (M, 3, 3)``.
        params: the true physical parameters.
        grid: from :func:`inertia_grid`.

    Raises:
        ValueError: the grid is empty, or the model's matrices have the wrong shape or are
            not finite.
    """
    if not isinstance(params, QuadrotorParams):
        raise ValueError(f"params must be a QuadrotorParams; got {type(params).__name__}")
    q = grid.q
    if q.shape[0] == 0:
        raise ValueError("the grid holds no points on the data's support")
    D = np.asarray(model.inertia_matrix(q), dtype=np.float64)
    if D.shape != (q.shape[0], 3, 3):
        raise ValueError(
            f"model.inertia_matrix must return shape ({q.shape[0]}, 3, 3); got {D.shape}"
        )
    if not np.all(np.isfinite(D)):
        raise ValueError("model.inertia_matrix returned non-finite values on the grid")
    J = inertia_matrix(q, params)
    scale = float(np.max(np.abs(J)))
    max_abs: dict[str, float] = {}
    scaled: dict[str, float] = {}
    relative: dict[str, float | None] = {}
    for name, (r, s) in ENTRY_INDICES.items():
        err = float(np.max(np.abs(D[:, r, s] - J[:, r, s])))
        own = float(np.max(np.abs(J[:, r, s])))
        max_abs[name] = err
        scaled[name] = err / scale
        relative[name] = err / own if own > ZERO_ENTRY_FRACTION * scale else None
    worst = max(scaled, key=scaled.__getitem__)
    symmetric = 0.5 * (D + D.transpose(0, 2, 1))
    min_eig = float(np.linalg.eigvalsh(symmetric)[:, 0].min())
    truth_min_eig = float(np.linalg.eigvalsh(J)[:, 0].min())
    return InertiaErrors(
        max_abs=max_abs,
        scaled=scaled,
        relative=relative,
        scale=scale,
        worst_entry=worst,
        worst_scaled=scaled[worst],
        min_eigenvalue=min_eig,
        truth_min_eigenvalue=truth_min_eig,
        positive_definite=min_eig > 0.0,
        n_points=int(q.shape[0]),
    )


def steep_transitions(model: Any, df: pd.DataFrame) -> list[dict[str, Any]]:
    """The membership transitions of ``model`` (a
    :class:`~problems.quadrotor.fuzzy.FuzzyInertiaModel`) narrower than
    :data:`~problems.quadrotor.fuzzy.STEEP_WIDTH` of their range, with the number of samples of
    the training data set ``df`` inside each (:meth:`FuzzyInertiaModel.steep_transitions`)."""
    _, q, _, _, _ = dataset_arrays(df)
    return model.steep_transitions(STEEP_WIDTH, q=q)


def steep_transition_warning(steep: list[dict[str, Any]]) -> str | None:
    """What a user is told about :func:`steep_transitions` (the first three), or None if
    there are none."""
    if not steep:
        return None
    shown_ = "; ".join(
        f"{r['partition']} between {r['lo']:.4g} and {r['hi']:.4g} rad "
        f"({100 * r['width']:.2g} % of its range, training samples inside: {r['samples']})"
        for r in steep[:3]
    )
    return (
        f"{len(steep)} membership transition(s) narrower than "
        f"{100 * STEEP_WIDTH:g} % of the range: "
        f"{shown_}{'; ...' if len(steep) > 3 else ''}. The model's dD/dq, and its torques on "
        "flights that cross them, can be far off where no training sample constrains them"
    )
