"""Ground-truth rotational dynamics of the quadrotor (Nemes 2016, eqs. 1-3; Lozano 2010).

Generalised coordinates q = (phi, theta, psi), Z-Y-X Euler angles (roll, pitch, yaw). Body rates
are w = W(q) dq and the kinetic energy is T = 1/2 w^T I w with I = diag(Ix, Iy, Iz), so the
inertia matrix is J(q) = W(q)^T I W(q). The Euler-Lagrange equation gives the generalised torques

    tau_i = sum_j D_ij(q) ddq_j + sum_{j,k} G_ijk(q) dq_j dq_k,
    G_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i)     (Christoffel symbols, first kind).

All functions are vectorised over N samples: ``q``, ``dq``, ``ddq`` are (N, 3) arrays in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "QuadrotorParams",
    "euler_rate_matrix",
    "inertia_matrix",
    "inertia_matrix_gradient",
    "christoffel",
    "coriolis_matrix",
    "inverse_dynamics",
    "kinetic_energy",
]


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters; defaults are the paper's (Lozano 2010), SI units.

    mass [kg], gravity [m/s^2], thrust_factor k [N s^2] (rotor thrust f = k w^2), drag_factor b
    [N m s^2] (rotor reaction torque b w^2), Ix, Iy, Iz [kg m^2] principal moments of inertia.
    """

    mass: float = 6.0
    gravity: float = 9.81
    thrust_factor: float = 121.5e-6
    drag_factor: float = 2.7e-6
    Ix: float = 0.6
    Iy: float = 0.6
    Iz: float = 0.6

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(
                value, int | float | np.floating | np.integer
            ):
                raise ValueError(
                    f"QuadrotorParams.{f.name} must be a positive finite number; got {value!r}"
                )
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"QuadrotorParams.{f.name} must be a positive finite number; got {value!r}"
                )
            object.__setattr__(self, f.name, float(value))

    @property
    def inertia(self) -> np.ndarray:
        """The body inertia tensor diag(Ix, Iy, Iz)."""
        return np.diag([self.Ix, self.Iy, self.Iz])


def _as_states(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1 and a.shape[0] == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(
            f"{name} must have shape (N, 3) ordered (phi, theta, psi); got shape {a.shape}"
        )
    return a


def euler_rate_matrix(q: np.ndarray) -> np.ndarray:
    """W(q), shape (N, 3, 3), such that the body angular rate is w = W(q) dq."""
    q = _as_states(q, "q")
    sp, cp = np.sin(q[:, 0]), np.cos(q[:, 0])
    st, ct = np.sin(q[:, 1]), np.cos(q[:, 1])
    W = np.zeros((q.shape[0], 3, 3))
    W[:, 0, 0] = 1.0
    W[:, 0, 2] = -st
    W[:, 1, 1] = cp
    W[:, 1, 2] = sp * ct
    W[:, 2, 1] = -sp
    W[:, 2, 2] = cp * ct
    return W


def _euler_rate_matrix_gradient(q: np.ndarray) -> np.ndarray:
    """dW/dq_k, shape (N, 3, 3, 3) indexed [n, k, row, col] (W does not depend on psi)."""
    sp, cp = np.sin(q[:, 0]), np.cos(q[:, 0])
    st, ct = np.sin(q[:, 1]), np.cos(q[:, 1])
    dW = np.zeros((q.shape[0], 3, 3, 3))
    # d/dphi
    dW[:, 0, 1, 1] = -sp
    dW[:, 0, 1, 2] = cp * ct
    dW[:, 0, 2, 1] = -cp
    dW[:, 0, 2, 2] = -sp * ct
    # d/dtheta
    dW[:, 1, 0, 2] = -ct
    dW[:, 1, 1, 2] = -sp * st
    dW[:, 1, 2, 2] = -cp * st
    return dW


def inertia_matrix(q: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """J(q) = W^T I W, shape (N, 3, 3), symmetric positive definite away from theta = +-pi/2."""
    params = params or QuadrotorParams()
    W = euler_rate_matrix(q)
    Id = np.array([params.Ix, params.Iy, params.Iz])
    return np.einsum("nri,r,nrj->nij", W, Id, W)


def inertia_matrix_gradient(q: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """dJ/dq_k, shape (N, 3, 3, 3) indexed [n, i, j, k] = dD_ij / dq_k."""
    params = params or QuadrotorParams()
    q = _as_states(q, "q")
    W = euler_rate_matrix(q)
    dW = _euler_rate_matrix_gradient(q)
    Id = np.array([params.Ix, params.Iy, params.Iz])
    half = np.einsum("nkri,r,nrj->nijk", dW, Id, W)  # (dW_k)^T I W
    return half + half.transpose(0, 2, 1, 3)


def christoffel(q: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """Christoffel symbols of the first kind G_ijk, shape (N, 3, 3, 3) indexed [n, i, j, k].

    G_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i); symmetric in (j, k).
    """
    dD = inertia_matrix_gradient(q, params)  # [n, i, j, k] = dD_ij/dq_k
    return 0.5 * (dD + dD.transpose(0, 1, 3, 2) - dD.transpose(0, 3, 1, 2))


def coriolis_matrix(
    q: np.ndarray, dq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """C(q, dq) with C_ij = sum_k G_ijk dq_k, shape (N, 3, 3); dJ/dt - 2 C is skew-symmetric."""
    dq = _as_states(dq, "dq")
    return np.einsum("nijk,nk->nij", christoffel(q, params), dq)


def inverse_dynamics(
    q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """Generalised torques (tau_phi, tau_theta, tau_psi), shape (N, 3)."""
    q, dq, ddq = _as_states(q, "q"), _as_states(dq, "dq"), _as_states(ddq, "ddq")
    if not (q.shape == dq.shape == ddq.shape):
        raise ValueError(
            f"q, dq and ddq must have the same shape; got {q.shape}, {dq.shape}, {ddq.shape}"
        )
    J = inertia_matrix(q, params)
    G = christoffel(q, params)
    return np.einsum("nij,nj->ni", J, ddq) + np.einsum("nijk,nj,nk->ni", G, dq, dq)


def kinetic_energy(
    q: np.ndarray, dq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """Rotational kinetic energy T = 1/2 dq^T J(q) dq, shape (N,)."""
    dq = _as_states(dq, "dq")
    return 0.5 * np.einsum("ni,nij,nj->n", dq, inertia_matrix(q, params), dq)
