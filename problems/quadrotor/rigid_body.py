"""The rigid-body white-box: least squares on the six entries of a constant body inertia tensor.

A rigid vehicle has ``J(q) = W(q)^T I W(q)`` with one constant symmetric tensor ``I``, and the
Euler-Lagrange torques of ``J`` are linear in ``J``, hence in the six entries
``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)`` of ``I``:

    tau(q, dq, ddq) = sum_k I_k tau_k(q, dq, ddq),     tau_k the torques of W^T E_k W,

``E_k`` the symmetric unit tensor of entry ``k``. :func:`fit_rigid_body` solves that least
squares (``3N`` equations, 6 unknowns: no search, no seed) and, with ``physical=True``
(the default), constrains ``I`` to a physically valid tensor: ``I = tr(S) 1 - S`` with the
second-moment tensor ``S = integral r r^T dm`` positive semi-definite, which is the same as
positive principal moments obeying the triangle inequalities ``I_a + I_b >= I_c``. The
constrained fit parametrises ``S = L L^T`` (``L`` lower triangular) and minimises the same
residual by :func:`scipy.optimize.least_squares`, started from the unconstrained solution's
projection; when the unconstrained tensor is already valid it is the answer.

On a rigid vehicle the white-box is exact up to the noise; where ``J(q)`` is no
``W^T I W`` (a world-levelled gimbal, a payload that moves with attitude:
:mod:`problems.quadrotor.physics.payloads`) it is biased, and its test error says by how much.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from evo.atomic import atomic_write
from problems.quadrotor.physics.data import dataset_arrays
from problems.quadrotor.physics.model import (
    body_inertia_matrix,
    body_inertia_matrix_gradient,
    euler_lagrange_torques,
    motion_states,
)

__all__ = [
    "TENSOR_ENTRIES",
    "RigidBodyModel",
    "RigidBodyFit",
    "tensor_torque_basis",
    "tensor_dict",
    "read_tensor_document",
    "save_document",
    "tensor_from_entries",
    "entries_of_tensor",
    "physically_valid",
    "fit_rigid_body",
    "fit_rigid_body_arrays",
]

#: The six entries of the body tensor, in the order of :func:`tensor_torque_basis`'s columns.
TENSOR_ENTRIES: dict[str, tuple[int, int]] = {
    "Ixx": (0, 0),
    "Ixy": (0, 1),
    "Ixz": (0, 2),
    "Iyy": (1, 1),
    "Iyz": (1, 2),
    "Izz": (2, 2),
}


def tensor_from_entries(entries: np.ndarray) -> np.ndarray:
    """The symmetric ``(3, 3)`` tensor of the six entries ``(6,)`` (:data:`TENSOR_ENTRIES`)."""
    e = np.asarray(entries, dtype=np.float64)
    if e.shape != (6,):
        raise ValueError(
            f"entries must have shape (6,) ordered {list(TENSOR_ENTRIES)}; got {e.shape}"
        )
    tensor = np.zeros((3, 3))
    for value, (r, s) in zip(e, TENSOR_ENTRIES.values(), strict=True):
        tensor[r, s] = tensor[s, r] = value
    return tensor


def entries_of_tensor(tensor: np.ndarray) -> np.ndarray:
    """The six entries ``(6,)`` of a symmetric ``(3, 3)`` tensor."""
    t = np.asarray(tensor, dtype=np.float64)
    return np.array([t[r, s] for r, s in TENSOR_ENTRIES.values()])


def tensor_dict(tensor: np.ndarray) -> dict[str, float]:
    """The six entries of a symmetric tensor by name (JSON-able)."""
    return dict(zip(TENSOR_ENTRIES, entries_of_tensor(tensor).tolist(), strict=True))


def read_tensor_document(d: Any, fmt: str) -> np.ndarray:
    """The tensor of a model document of format ``fmt`` (its ``tensor`` table by name).

    Raises:
        ValueError: another format, or a missing or bad entry.
    """
    if not isinstance(d, dict) or d.get("format") != fmt:
        raise ValueError(f"not a {fmt} document")
    try:
        entries = [float(d["tensor"][name]) for name in TENSOR_ENTRIES]
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{fmt}: tensor must hold {list(TENSOR_ENTRIES)} ({exc})") from None
    return tensor_from_entries(np.array(entries))


def save_document(document: dict, path: str | os.PathLike) -> Path:
    """Write a model document as JSON, atomically."""
    text = json.dumps(document, indent=2)
    return atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def _unit(index: tuple[int, int]) -> np.ndarray:
    E = np.zeros((3, 3))
    r, s = index
    E[r, s] = E[s, r] = 1.0
    return E


def tensor_torque_basis(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """The torques of each unit tensor, shape ``(N, 3, 6)``: ``tau = basis @ entries``.

    Args:
        q, dq, ddq: ``(N, 3)`` attitudes, rates and accelerations.
    """
    q, dq, ddq = motion_states(q, dq, ddq)
    columns = []
    for index in TENSOR_ENTRIES.values():
        E = _unit(index)
        columns.append(
            euler_lagrange_torques(
                body_inertia_matrix(q, E), body_inertia_matrix_gradient(q, E), dq, ddq
            )
        )
    return np.stack(columns, axis=-1)


def second_moment(tensor: np.ndarray) -> np.ndarray:
    """``S = tr(I)/2 1 - I``, the second-moment tensor whose ``tr(S) 1 - S`` is ``I``."""
    t = np.asarray(tensor, dtype=np.float64)
    return 0.5 * np.trace(t) * np.eye(3) - t


def physically_valid(tensor: np.ndarray, rtol: float = 1e-12) -> bool:
    """Whether ``tensor`` is a body's inertia tensor: symmetric, positive definite, and its
    second-moment tensor positive semi-definite (the principal moments' triangle
    inequalities), each to ``rtol`` of the trace."""
    t = np.asarray(tensor, dtype=np.float64)
    scale = abs(float(np.trace(t))) or 1.0
    if t.shape != (3, 3) or np.abs(t - t.T).max() > rtol * scale:
        return False
    return bool(
        np.linalg.eigvalsh(t)[0] > 0 and np.linalg.eigvalsh(second_moment(t))[0] >= -rtol * scale
    )


class RigidBodyModel:
    """A rigid body's inertia matrix ``J(q) = W^T I W`` with a constant body tensor ``I``.

    Quacks like :class:`~problems.quadrotor.fuzzy.FuzzyInertiaModel` for the assessment
    (``torque``, ``inertia_matrix``, ``inertia_matrix_gradient``, ``save``).

    Args:
        tensor: ``(3, 3)`` symmetric body tensor [kg m^2].
        provenance: free JSON-able metadata.
    """

    FORMAT = "fuzzygenetic.RigidBodyModel/1"

    def __init__(self, tensor: np.ndarray, provenance: dict | None = None) -> None:
        t = np.asarray(tensor, dtype=np.float64)
        if t.shape != (3, 3) or not np.all(np.isfinite(t)) or np.abs(t - t.T).max() > 0:
            raise ValueError(f"tensor must be a finite symmetric (3, 3) array; got {t!r}")
        self.tensor = t
        self.provenance = dict(provenance or {})

    n_linear = 6

    def inertia_matrix(self, q: np.ndarray) -> np.ndarray:
        """``(N, 3, 3)``."""
        return body_inertia_matrix(q, self.tensor)

    def inertia_matrix_gradient(self, q: np.ndarray) -> np.ndarray:
        """``(N, 3, 3, 3)`` indexed ``[n, i, j, k] = dD_ij / dq_k``."""
        return body_inertia_matrix_gradient(q, self.tensor)

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Generalised torques ``(N, 3)``."""
        q, dq, ddq = motion_states(q, dq, ddq)
        return euler_lagrange_torques(
            self.inertia_matrix(q), self.inertia_matrix_gradient(q), dq, ddq
        )

    def structure_summary(self) -> dict[str, dict[str, Any]]:
        """Every entry of ``D`` is a fixed function of (phi, theta): no memberships."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": self.FORMAT,
            "tensor": tensor_dict(self.tensor),
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> RigidBodyModel:
        return cls(read_tensor_document(d, cls.FORMAT), d.get("provenance"))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, atomically."""
        return save_document(self.to_dict(), path)


@dataclass(frozen=True)
class RigidBodyFit:
    """The result of :func:`fit_rigid_body`.

    Attributes:
        model: the identified rigid body (the constrained tensor when ``physical``).
        unconstrained: ``(3, 3)`` the plain least-squares tensor.
        unconstrained_valid: whether that tensor is physically valid (:func:`physically_valid`).
        physical: whether the fit was constrained to a valid tensor.
        cost_increase: relative increase of the residual norm the constraint cost (0 when the
            unconstrained tensor was valid or ``physical`` is False).
    """

    model: RigidBodyModel
    unconstrained: np.ndarray
    unconstrained_valid: bool
    physical: bool
    cost_increase: float

    def summary(self) -> dict[str, Any]:
        """JSON-able: the tensor, its principal moments, and the constraint's effect."""
        return {
            "tensor": tensor_dict(self.model.tensor),
            "principal_moments": np.linalg.eigvalsh(self.model.tensor).tolist(),
            "unconstrained_tensor": tensor_dict(self.unconstrained),
            "unconstrained_valid": self.unconstrained_valid,
            "physical": self.physical,
            "cost_increase": self.cost_increase,
        }


def _tensor_of_cholesky(x: np.ndarray) -> np.ndarray:
    L = np.zeros((3, 3))
    L[np.tril_indices(3)] = x
    S = L @ L.T
    return np.trace(S) * np.eye(3) - S


def _constrained_tensor(A: np.ndarray, y: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The valid tensor of least residual ``||A entries(I) - y||`` (``I = tr(S) 1 - S``,
    ``S = L L^T``), from the projection of ``start``.

    The residual is reduced to six rows first (``||A x - y||^2 = ||R x - c||^2 + const`` with
    ``A = Q R``). The problem is convex in ``S``; a full-rank ``L`` started well inside the
    cone (every eigenvalue of ``S`` at least a tenth of the mean) avoids the rank-deficient
    saddle points of the ``L L^T`` parametrisation.
    """
    Q, R = np.linalg.qr(A)
    c = Q.T @ y
    w, V = np.linalg.eigh(second_moment(start))
    floor = 0.1 * max(float(np.mean(np.maximum(w, 0.0))), 1e-12 * abs(float(np.trace(start))))
    L0 = np.linalg.cholesky((V * np.maximum(w, floor)) @ V.T)
    solution = least_squares(
        lambda x: R @ entries_of_tensor(_tensor_of_cholesky(x)) - c,
        L0[np.tril_indices(3)],
        method="trf",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
        max_nfev=10000,
    )
    return _tensor_of_cholesky(solution.x)


def fit_rigid_body_arrays(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    tau: np.ndarray,
    *,
    physical: bool = True,
    provenance: dict | None = None,
) -> RigidBodyFit:
    """:func:`fit_rigid_body` on arrays ``(N, 3)``."""
    basis = tensor_torque_basis(q, dq, ddq)
    A = basis.transpose(1, 0, 2).reshape(-1, 6)  # component-major rows, as the regression's
    y = np.asarray(tau, dtype=np.float64).T.reshape(-1)
    if A.shape[0] != y.shape[0]:
        raise ValueError(f"tau must have shape {np.shape(q)} like q; got {np.shape(tau)}")
    if not np.all(np.isfinite(y)):
        raise ValueError("tau must be finite")
    entries, *_ = np.linalg.lstsq(A, y, rcond=None)
    unconstrained = tensor_from_entries(entries)
    valid = physically_valid(unconstrained)
    tensor, increase = unconstrained, 0.0
    if physical and not valid:
        tensor = _constrained_tensor(A, y, unconstrained)
        base = float(np.linalg.norm(A @ entries - y))
        fitted = float(np.linalg.norm(A @ entries_of_tensor(tensor) - y))
        increase = fitted / base - 1.0 if base > 0 else float("inf")
    prov = {"method": "rigid-body", "n_samples": int(np.shape(q)[0]), **(provenance or {})}
    return RigidBodyFit(
        RigidBodyModel(tensor, prov), unconstrained, valid, bool(physical), increase
    )


def fit_rigid_body(
    train: Any, *, physical: bool = True, provenance: dict | None = None
) -> RigidBodyFit:
    """Least squares on the six body-tensor entries (module docstring).

    Args:
        train: a data-set table (:mod:`problems.quadrotor.physics.data`).
        physical: constrain the tensor to a physically valid one.
        provenance: recorded in the model.

    Returns:
        The :class:`RigidBodyFit`.
    """
    _, q, dq, ddq, tau = dataset_arrays(train)
    return fit_rigid_body_arrays(q, dq, ddq, tau, physical=physical, provenance=provenance)
