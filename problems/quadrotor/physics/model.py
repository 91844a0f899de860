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
import warnings
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from evo.messages import shown
from problems.quadrotor.physics import payloads

__all__ = [
    "QuadrotorParams",
    "euler_rate_matrix",
    "inertia_matrix",
    "inertia_matrix_gradient",
    "body_inertia_matrix",
    "body_inertia_matrix_gradient",
    "christoffel",
    "christoffel_from_gradient",
    "coriolis_matrix",
    "as_states",
    "motion_states",
    "euler_lagrange_torques",
    "inverse_dynamics",
    "kinetic_energy",
]

#: The off-diagonal inertia fields of :class:`QuadrotorParams`.
PRODUCTS_OF_INERTIA = ("Ixy", "Ixz", "Iyz")
#: The payload fields of :class:`QuadrotorParams` that may be any finite number (geometry).
PAYLOAD_GEOMETRY = ("slider_x0", "slider_z", "slider_travel")
#: The payload fields that must be >= 0 (0: no such payload).
PAYLOAD_AMOUNTS = ("gimbal_Iz", "slider_mass")


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters; defaults are the paper's (Lozano 2010), SI units.

    mass [kg], gravity [m/s^2], thrust_factor k [N s^2] (rotor thrust f = k w^2), drag_factor b
    [N m s^2] (rotor reaction torque b w^2), Ix, Iy, Iz [kg m^2] the moments of inertia about
    the body axes; Ixy, Ixz, Iyz [kg m^2] the off-diagonal entries of the body inertia tensor
    (products of inertia, default 0: principal axes), which must leave it positive definite.

    Payloads that make ``J(q)`` differ from ``W^T I W`` for every constant ``I``
    (:mod:`problems.quadrotor.physics.payloads`, default none): ``gimbal_Iz`` [kg m^2] the
    vertical moment of a world-levelled camera gimbal (``J += gimbal_Iz e3 e3^T``);
    ``slider_mass`` [kg] a battery on a sprung rail along body x at
    ``r(theta) = (slider_x0 + slider_travel sin(theta), 0, slider_z)`` [m]
    (``J += m B^T B``).
    """

    mass: float = 6.0
    gravity: float = 9.81
    thrust_factor: float = 121.5e-6
    drag_factor: float = 2.7e-6
    Ix: float = 0.6
    Iy: float = 0.6
    Iz: float = 0.6
    Ixy: float = 0.0
    Ixz: float = 0.0
    Iyz: float = 0.0
    gimbal_Iz: float = 0.0
    slider_mass: float = 0.0
    slider_x0: float = 0.0
    slider_z: float = 0.0
    slider_travel: float = 0.0

    def __post_init__(self) -> None:
        for name in PRODUCTS_OF_INERTIA + PAYLOAD_GEOMETRY:
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float | np.floating | np.integer)
                or not math.isfinite(value)
            ):
                raise ValueError(
                    f"QuadrotorParams.{name} must be a finite number; got {shown(value)}"
                )
            object.__setattr__(self, name, float(value))
        for name in PAYLOAD_AMOUNTS:
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float | np.floating | np.integer)
                or not (math.isfinite(value) and value >= 0)
            ):
                raise ValueError(
                    f"QuadrotorParams.{name} must be a finite number >= 0 (0: no such payload); "
                    f"got {shown(value)}"
                )
            object.__setattr__(self, name, float(value))
        for f in fields(self):
            if f.name in PRODUCTS_OF_INERTIA + PAYLOAD_GEOMETRY + PAYLOAD_AMOUNTS:
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(
                value, int | float | np.floating | np.integer
            ):
                raise ValueError(
                    f"QuadrotorParams.{f.name} must be a positive finite number; got {shown(value)}"
                )
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"QuadrotorParams.{f.name} must be a positive finite number; got {shown(value)}"
                )
            object.__setattr__(self, f.name, float(value))
        if self.has_products and np.linalg.eigvalsh(self.inertia)[0] <= 0:
            raise ValueError(
                "QuadrotorParams: the inertia tensor with products of inertia Ixy, Ixz, Iyz = "
                f"{self.Ixy:g}, {self.Ixz:g}, {self.Iyz:g} is not positive definite"
            )

    @property
    def has_products(self) -> bool:
        """Whether any product of inertia is non-zero (the body axes are not principal)."""
        return any(getattr(self, name) != 0.0 for name in PRODUCTS_OF_INERTIA)

    @property
    def rigid(self) -> bool:
        """Whether ``J(q) = W^T I W`` with the constant :attr:`inertia` (no payload)."""
        return self.gimbal_Iz == 0.0 and self.slider_mass == 0.0

    @property
    def inertia(self) -> np.ndarray:
        """The body inertia tensor ``[[Ix, Ixy, Ixz], [Ixy, Iy, Iyz], [Ixz, Iyz, Iz]]``."""
        return np.array(
            [
                [self.Ix, self.Ixy, self.Ixz],
                [self.Ixy, self.Iy, self.Iyz],
                [self.Ixz, self.Iyz, self.Iz],
            ]
        )

    @property
    def products(self) -> np.ndarray:
        """The off-diagonal part of :attr:`inertia`, ``(3, 3)``."""
        return self.inertia - np.diag([self.Ix, self.Iy, self.Iz])


def as_states(x: np.ndarray, name: str) -> np.ndarray:
    """``x`` as a float ``(N, 3)`` array (one state ``(3,)`` becomes ``(1, 3)``).

    Raises:
        ValueError: naming ``name`` if the shape is not ``(N, 3)`` or ``(3,)``.
    """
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
    q = as_states(q, "q")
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
    q = as_states(q, "q")
    W = euler_rate_matrix(q)
    Id = np.array([params.Ix, params.Iy, params.Iz])
    J = np.einsum("nri,r,nrj->nij", W, Id, W)
    if params.has_products:  # a separate term: principal axes keep their rounding
        J = J + np.einsum("nri,rs,nsj->nij", W, params.products, W)
    if not params.rigid:  # likewise for the payloads
        J = J + _payload_inertia(q, W, params)
    return J


def _payload_inertia(q: np.ndarray, W: np.ndarray, params: QuadrotorParams) -> np.ndarray:
    """The payloads' part of J(q) (:mod:`problems.quadrotor.physics.payloads`), (N, 3, 3)."""
    J = payloads.gimbal_inertia(q.shape[0], params.gimbal_Iz)
    if params.slider_mass > 0:
        J = J + payloads.slider_inertia(q, W, *_slider(params))
    return J


def _slider(params: QuadrotorParams) -> tuple[float, float, float, float]:
    return params.slider_mass, params.slider_x0, params.slider_z, params.slider_travel


def inertia_matrix_gradient(q: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """dJ/dq_k, shape (N, 3, 3, 3) indexed [n, i, j, k] = dD_ij / dq_k."""
    params = params or QuadrotorParams()
    q = as_states(q, "q")
    W = euler_rate_matrix(q)
    dW = _euler_rate_matrix_gradient(q)
    Id = np.array([params.Ix, params.Iy, params.Iz])
    half = np.einsum("nkri,r,nrj->nijk", dW, Id, W)  # (dW_k)^T I W
    if params.has_products:
        half = half + np.einsum("nkri,rs,nsj->nijk", dW, params.products, W)
    dJ = half + half.transpose(0, 2, 1, 3)
    if params.slider_mass > 0:  # the gimbal's part is constant
        dJ = dJ + payloads.slider_inertia_gradient(q, W, dW, *_slider(params))
    return dJ


def body_inertia_matrix(q: np.ndarray, tensor: np.ndarray) -> np.ndarray:
    """``W(q)^T I W(q)`` for any constant body tensor ``I`` ``(3, 3)``, shape ``(N, 3, 3)``:
    a rigid body's inertia matrix (the rigid-body white-box's model)."""
    W = euler_rate_matrix(q)
    return np.einsum("nri,rs,nsj->nij", W, np.asarray(tensor, dtype=np.float64), W)


def body_inertia_matrix_gradient(q: np.ndarray, tensor: np.ndarray) -> np.ndarray:
    """``d(W^T I W)/dq_k``, shape ``(N, 3, 3, 3)`` indexed ``[n, i, j, k]``."""
    q = as_states(q, "q")
    W = euler_rate_matrix(q)
    dW = _euler_rate_matrix_gradient(q)
    half = np.einsum("nkri,rs,nsj->nijk", dW, np.asarray(tensor, dtype=np.float64), W)
    return half + half.transpose(0, 2, 1, 3)


def christoffel(q: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """Christoffel symbols of the first kind G_ijk, shape (N, 3, 3, 3) indexed [n, i, j, k].

    G_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i); symmetric in (j, k).
    """
    return christoffel_from_gradient(inertia_matrix_gradient(q, params))


def christoffel_from_gradient(dD: np.ndarray) -> np.ndarray:
    """Christoffel symbols of the first kind of any inertia matrix from its gradient.

    Args:
        dD: ``(N, 3, 3, 3)`` indexed ``[n, i, j, k] = dD_ij / dq_k`` (symmetric in i, j).

    Returns:
        ``G`` ``(N, 3, 3, 3)`` with ``G_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i)``.
    """
    return 0.5 * (dD + dD.transpose(0, 1, 3, 2) - dD.transpose(0, 3, 1, 2))


def coriolis_matrix(
    q: np.ndarray, dq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """C(q, dq) with C_ij = sum_k G_ijk dq_k, shape (N, 3, 3); dJ/dt - 2 C is skew-symmetric."""
    dq = as_states(dq, "dq")
    return np.einsum("nijk,nk->nij", christoffel(q, params), dq)


def motion_states(
    q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q``, ``dq``, ``ddq`` as float ``(N, 3)`` arrays of one shape (see :func:`as_states`)."""
    q, dq, ddq = as_states(q, "q"), as_states(dq, "dq"), as_states(ddq, "ddq")
    if not (q.shape == dq.shape == ddq.shape):
        raise ValueError(
            f"q, dq and ddq must have the same shape; got {q.shape}, {dq.shape}, {ddq.shape}"
        )
    return q, dq, ddq


def euler_lagrange_torques(
    D: np.ndarray, dD: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> np.ndarray:
    """The Euler-Lagrange torques of any inertia matrix (eq. 3), shape ``(N, 3)``.

    ``tau_i = sum_j D_ij ddq_j + sum_{j,k} G_ijk dq_j dq_k`` with ``G`` from
    :func:`christoffel_from_gradient`. Used for the ground truth (:func:`inverse_dynamics`) and
    for identified models alike.

    Args:
        D: ``(N, 3, 3)`` inertia matrices.
        dD: ``(N, 3, 3, 3)`` their gradients ``[n, i, j, k] = dD_ij / dq_k``.
        dq, ddq: ``(N, 3)`` rates and accelerations.
    """
    G = christoffel_from_gradient(dD)
    return np.einsum("nij,nj->ni", D, ddq) + np.einsum("nijk,nj,nk->ni", G, dq, dq)


def inverse_dynamics(
    q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """Generalised torques (tau_phi, tau_theta, tau_psi), shape (N, 3)."""
    q, dq, ddq = motion_states(q, dq, ddq)
    return euler_lagrange_torques(
        inertia_matrix(q, params), inertia_matrix_gradient(q, params), dq, ddq
    )


def kinetic_energy(
    q: np.ndarray, dq: np.ndarray, params: QuadrotorParams | None = None
) -> np.ndarray:
    """Rotational kinetic energy T = 1/2 dq^T J(q) dq, shape (N,)."""
    dq = as_states(dq, "dq")
    return 0.5 * np.einsum("ni,nij,nj->n", dq, inertia_matrix(q, params), dq)


# --------------------------------------------------------------------------------------------
# conversions: body torques, total thrust, rotor speeds
# --------------------------------------------------------------------------------------------
#
# Rotor layout ("plus" configuration), body frame x forward, y left, z up (thrust along +z_B):
# rotor 1 at (+l, 0), rotor 2 at (0, +l), rotor 3 at (-l, 0), rotor 4 at (0, -l). Rotor i gives
# thrust f_i = k w_i^2 along +z_B and a reaction torque +-b w_i^2 about z_B; rotors 1 and 3 spin
# clockwise seen from above (reaction +b w^2), rotors 2 and 4 counter-clockwise (-b w^2):
#
#     U     = k (w1^2 + w2^2 + w3^2 + w4^2)
#     tau_x = l k (w2^2 - w4^2)
#     tau_y = l k (w3^2 - w1^2)
#     tau_z = b (w1^2 - w2^2 + w3^2 - w4^2)

__all__ += [
    "DEFAULT_ARM_LENGTH",
    "RotorSpeeds",
    "generalised_torques",
    "body_torques",
    "total_thrust",
    "mixer_matrix",
    "rotor_speeds",
]

#: Distance [m] from the centre of mass to each rotor axis. The paper does not give it; 0.25 m is
#: our assumption for a 6 kg vehicle. Pass ``arm_length`` explicitly for a real airframe.
DEFAULT_ARM_LENGTH = 0.25


def generalised_torques(q: np.ndarray, tau_body: np.ndarray) -> np.ndarray:
    """Generalised torques tau = W(q)^T tau_B from body torques, shape (N, 3).

    This is power invariance: tau . dq = tau_B . w with w = W(q) dq.

    Args:
        q: attitude ``(N, 3)`` (phi, theta, psi) [rad].
        tau_body: body-frame torques ``(N, 3)`` about (x_B, y_B, z_B) [N m].
    """
    q = as_states(q, "q")
    tau_body = as_states(tau_body, "tau_body")
    if q.shape != tau_body.shape:
        raise ValueError(
            f"q and tau_body must have the same shape; got {q.shape}, {tau_body.shape}"
        )
    return np.einsum("nri,nr->ni", euler_rate_matrix(q), tau_body)


def body_torques(q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Body torques tau_B solving W(q)^T tau_B = tau, shape (N, 3).

    Args:
        q: attitude ``(N, 3)`` (phi, theta, psi) [rad].
        tau: generalised torques ``(N, 3)`` (tau_phi, tau_theta, tau_psi) [N m].

    Raises:
        ValueError: shapes differ, or W is singular (|cos(theta)| < 1e-12, the Z-Y-X
            gimbal lock at theta = +-pi/2); the message names the first such row.
    """
    q = as_states(q, "q")
    tau = as_states(tau, "tau")
    if q.shape != tau.shape:
        raise ValueError(f"q and tau must have the same shape; got {q.shape}, {tau.shape}")
    singular = np.flatnonzero(np.abs(np.cos(q[:, 1])) < 1e-12)
    if singular.size:
        raise ValueError(
            f"body torques are undefined at theta = +-pi/2 (gimbal lock); row {singular[0]} has "
            f"theta = {float(q[singular[0], 1])}"
        )
    Wt = euler_rate_matrix(q).transpose(0, 2, 1)
    return np.linalg.solve(Wt, tau[:, :, None])[:, :, 0]


def total_thrust(acceleration: np.ndarray, params: QuadrotorParams | None = None) -> np.ndarray:
    """Total rotor thrust U = m |(ddx, ddy, ddz + g)| from the flat outputs, shape (N,).

    Args:
        acceleration: ``(N, 3)`` second derivatives (ddx, ddy, ddz) of the position [m/s^2],
            z up.
        params: mass and gravity (default: the paper's).
    """
    params = params or QuadrotorParams()
    a = np.asarray(acceleration, dtype=np.float64)
    if a.ndim == 1 and a.shape[0] == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(
            f"acceleration must have shape (N, 3) ordered (ddx, ddy, ddz); got {a.shape}"
        )
    n = a + np.array([0.0, 0.0, params.gravity])
    return params.mass * np.linalg.norm(n, axis=1)


def _arm_length(arm_length: float) -> float:
    if isinstance(arm_length, bool) or not isinstance(
        arm_length, int | float | np.integer | np.floating
    ):
        raise ValueError(f"arm_length must be a positive finite number [m]; got {arm_length!r}")
    if not (math.isfinite(arm_length) and arm_length > 0):
        raise ValueError(f"arm_length must be a positive finite number [m]; got {arm_length!r}")
    return float(arm_length)


def mixer_matrix(
    params: QuadrotorParams | None = None, arm_length: float = DEFAULT_ARM_LENGTH
) -> np.ndarray:
    """M, shape (4, 4), with (U, tau_x, tau_y, tau_z) = M (w1^2, w2^2, w3^2, w4^2).

    The rotor layout is the "plus" configuration described at the top of this section.
    """
    params = params or QuadrotorParams()
    k, b, l = params.thrust_factor, params.drag_factor, _arm_length(arm_length)
    return np.array(
        [
            [k, k, k, k],
            [0.0, l * k, 0.0, -l * k],
            [-l * k, 0.0, l * k, 0.0],
            [b, -b, b, -b],
        ]
    )


class RotorSpeeds(NamedTuple):
    """Result of :func:`rotor_speeds`.

    Attributes:
        squared: w_i^2 [rad^2/s^2], shape (N, 4); negative where the demand is infeasible.
        speeds: w_i = sqrt(w_i^2) [rad/s], shape (N, 4); NaN where w_i^2 < 0.
        feasible: shape (N,), True where all four w_i^2 >= 0.
    """

    squared: np.ndarray
    speeds: np.ndarray
    feasible: np.ndarray


def rotor_speeds(
    thrust: np.ndarray,
    tau_body: np.ndarray,
    params: QuadrotorParams | None = None,
    arm_length: float = DEFAULT_ARM_LENGTH,
    strict: bool = False,
) -> RotorSpeeds:
    """Rotor speeds that produce a total thrust and body torques (inverse of the mixer).

    Args:
        thrust: total thrust U [N], shape (N,) (for example from :func:`total_thrust`).
        tau_body: body torques ``(N, 3)`` [N m] (for example from :func:`body_torques`).
        params: thrust factor k and drag factor b (default: the paper's).
        arm_length: l [m]; default :data:`DEFAULT_ARM_LENGTH` (an assumption, see there).
        strict: if True, raise on any infeasible sample instead of warning.

    Returns:
        :class:`RotorSpeeds` ``(squared, speeds, feasible)``. Infeasible samples (some
        w_i^2 < 0: the demanded torques need negative thrust from a rotor) are reported in
        ``feasible``, get NaN speeds, and trigger a ``RuntimeWarning`` naming how many there are
        and the first one.

    Raises:
        ValueError: bad shapes or arm length, or (``strict=True``) an infeasible sample.
    """
    params = params or QuadrotorParams()
    U = np.atleast_1d(np.asarray(thrust, dtype=np.float64))
    tau_body = as_states(tau_body, "tau_body")
    if U.ndim != 1 or U.shape[0] != tau_body.shape[0]:
        raise ValueError(
            f"thrust must have shape ({tau_body.shape[0]},) to match tau_body; got {U.shape}"
        )
    M = mixer_matrix(params, arm_length)
    demand = np.column_stack([U, tau_body])
    squared = np.linalg.solve(M, demand.T).T
    feasible = np.all(squared >= 0.0, axis=1)
    speeds = np.sqrt(np.where(squared >= 0.0, squared, np.nan))
    if not feasible.all():
        bad = np.flatnonzero(~feasible)
        message = (
            f"{bad.size} of {feasible.size} sample(s) need a negative squared rotor speed "
            f"(infeasible thrust/torque demand); first at row {bad[0]}: "
            f"w^2 = {squared[bad[0]].tolist()}"
        )
        if strict:
            raise ValueError(message)
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return RotorSpeeds(squared, speeds, feasible)
