"""Payloads that make the vehicle's inertia matrix J(q) differ from W^T I W for any constant I.

A rigid vehicle has ``J(q) = W(q)^T I W(q)`` with one constant body tensor ``I``, so its torques
are linear in the six entries of ``I`` (the rigid-body white-box of
:mod:`problems.quadrotor.rigid_body` fits them). Two payloads that break this, each added to
the airframe's kinetic energy (rotation about the fixed pivot, as for the airframe; the
generalised torques are the inertial ones, ``d/dt dT/d(dq) - dT/dq``: gravity and spring
forces are not part of them, as the airframe's centre of mass is at the pivot):

* **A world-levelled camera gimbal** (``gimbal_Iz`` [kg m^2]): the gimbal keeps the payload's
  roll and pitch at zero and turns it with the vehicle's yaw, so its rotation is ``R_z(psi)``,
  its angular velocity ``dpsi e3`` and its kinetic energy ``1/2 I_p dpsi^2`` (``I_p`` its moment
  about its vertical axis). In Euler-rate coordinates this adds

      J_gimbal = I_p e3 e3^T                      (a constant: only J33 changes),

  and no constant body tensor gives it: ``W^T dI W = e3 e3^T`` would need
  ``dI = W^-T e3 e3^T W^-1``, which turns with (phi, theta).
* **A battery on a sprung rail** (``slider_mass`` m [kg], ``slider_x0``, ``slider_z`` [m],
  ``slider_travel`` s [m]): a point mass on a rail along the body x axis at height ``z``,
  held by a spring and displaced quasi-statically by gravity's body-x component
  ``g sin(theta)``, so it sits at the body-frame position

      r(theta) = (x0 + s sin(theta), 0, z)        (s = m g / k_spring).

  Its body-frame velocity relative to the pivot is ``v = w x r + dr/dt = B(q) dq`` with

      B(q) = -[r]_x W(q) + s cos(theta) e1 e2^T   ([r]_x the cross-product matrix of r),

  and its kinetic energy ``1/2 m |v|^2`` adds ``J_slider = m B^T B``, which depends on theta
  through ``r`` and through the rail velocity (the ``e1 e2^T`` term), unlike any ``W^T I W``.

All functions are vectorised over N samples (``q`` ``(N, 3)``), gradients indexed
``[n, i, j, k] = dJ_ij / dq_k`` as in :mod:`problems.quadrotor.physics.model`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cross_matrix",
    "gimbal_inertia",
    "slider_position",
    "slider_velocity_matrix",
    "slider_inertia",
    "slider_inertia_gradient",
]


def cross_matrix(r: np.ndarray) -> np.ndarray:
    """``[r]_x``, shape ``(N, 3, 3)``, with ``[r]_x w = r x w`` for ``r`` ``(N, 3)``."""
    S = np.zeros((r.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -r[:, 2], r[:, 1]
    S[:, 1, 0], S[:, 1, 2] = r[:, 2], -r[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -r[:, 1], r[:, 0]
    return S


def gimbal_inertia(n: int, moment: float) -> np.ndarray:
    """``J_gimbal = I_p e3 e3^T`` at ``n`` attitudes, shape ``(n, 3, 3)`` (its gradient is 0)."""
    J = np.zeros((n, 3, 3))
    J[:, 2, 2] = moment
    return J


def slider_position(q: np.ndarray, x0: float, z: float, travel: float) -> np.ndarray:
    """``r(theta) = (x0 + s sin(theta), 0, z)``, shape ``(N, 3)`` [m]."""
    r = np.zeros((q.shape[0], 3))
    r[:, 0] = x0 + travel * np.sin(q[:, 1])
    r[:, 2] = z
    return r


def slider_velocity_matrix(
    q: np.ndarray, W: np.ndarray, x0: float, z: float, travel: float
) -> np.ndarray:
    """``B(q)``, shape ``(N, 3, 3)``: the slider's body-frame velocity is ``B(q) dq``.

    Args:
        q: ``(N, 3)`` attitudes.
        W: ``(N, 3, 3)`` the Euler-rate matrices at ``q``.
        x0, z, travel: the rail's geometry (module docstring).
    """
    B = -cross_matrix(slider_position(q, x0, z, travel)) @ W
    B[:, 0, 1] += travel * np.cos(q[:, 1])
    return B


def slider_inertia(
    q: np.ndarray, W: np.ndarray, mass: float, x0: float, z: float, travel: float
) -> np.ndarray:
    """``J_slider = m B^T B``, shape ``(N, 3, 3)``."""
    B = slider_velocity_matrix(q, W, x0, z, travel)
    return mass * np.einsum("nri,nrj->nij", B, B)


def slider_inertia_gradient(
    q: np.ndarray,
    W: np.ndarray,
    dW: np.ndarray,
    mass: float,
    x0: float,
    z: float,
    travel: float,
) -> np.ndarray:
    """``dJ_slider / dq_k = m (dB_k^T B + B^T dB_k)``, shape ``(N, 3, 3, 3)`` ``[n, i, j, k]``.

    Args:
        q, W: as :func:`slider_velocity_matrix`.
        dW: ``(N, 3, 3, 3)`` ``dW/dq_k`` indexed ``[n, k, row, col]``.
        mass, x0, z, travel: the slider (module docstring).
    """
    B = slider_velocity_matrix(q, W, x0, z, travel)
    S = cross_matrix(slider_position(q, x0, z, travel))
    dB = -np.einsum("nrs,nksj->nkrj", S, dW)  # -[r]_x dW_k
    ct, st = np.cos(q[:, 1]), np.sin(q[:, 1])
    dr_theta = np.zeros((q.shape[0], 3))
    dr_theta[:, 0] = travel * ct
    dB[:, 1] -= cross_matrix(dr_theta) @ W  # r depends on theta only
    dB[:, 1, 0, 1] -= travel * st  # d/dtheta of s cos(theta) e1 e2^T
    half = np.einsum("nkri,nrj->nijk", dB, B)
    return mass * (half + half.transpose(0, 2, 1, 3))
