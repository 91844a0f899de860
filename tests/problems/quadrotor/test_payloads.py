"""The payloads that make J(q) no rigid body's, against first principles.

References, independent of the model code's inertia matrices and Christoffel symbols: the
kinetic energy computed from the velocities themselves (the airframe's ``1/2 w.I w``, the
gimbal's ``1/2 I_p dpsi^2``, the slider's ``1/2 m |w x r + dr/dt|^2`` with ``dr/dt`` by a
complex step of ``r(q(t))``), and the torques as ``d/dt dT/d(dq) - dT/dq`` by finite
differences of that energy along ``q(t) = q + dq t + ddq t^2 / 2``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.physics.model import (
    QuadrotorParams,
    euler_rate_matrix,
    inertia_matrix,
    inverse_dynamics,
    kinetic_energy,
)

GIMBAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, gimbal_Iz=0.35)
SLIDER = QuadrotorParams(
    Ix=0.5, Iy=0.7, Iz=0.9, slider_mass=1.2, slider_x0=0.05, slider_z=-0.25, slider_travel=0.3
)
BOTH = QuadrotorParams(
    Ix=0.5, Iy=0.7, Iz=0.9, Ixy=0.02, Ixz=-0.04, Iyz=0.035, gimbal_Iz=0.2,
    slider_mass=0.8, slider_x0=-0.1, slider_z=0.15, slider_travel=0.2,
)  # fmt: skip


def slider_r(q: np.ndarray, p: QuadrotorParams) -> np.ndarray:
    """The rail position of the docstring, written again: (x0 + s sin(theta), 0, z)."""
    return np.column_stack(
        [
            p.slider_x0 + p.slider_travel * np.sin(q[:, 1]),
            np.zeros(len(q)),
            np.full(len(q), p.slider_z),
        ]
    )


def energy(q: np.ndarray, dq: np.ndarray, p: QuadrotorParams) -> np.ndarray:
    """Kinetic energy from the velocities: airframe, gimbal and slider, shape (N,)."""
    w = np.einsum("nij,nj->ni", euler_rate_matrix(q), dq)
    T = 0.5 * np.einsum("ni,ij,nj->n", w, p.inertia, w) + 0.5 * p.gimbal_Iz * dq[:, 2] ** 2
    h = 1e-30  # dr/dt = (dr/dq) dq by a complex step along dq (exact to rounding)
    r_dot = slider_r(q + 1j * h * dq, p).imag / h
    v = np.cross(w, slider_r(q, p)) + r_dot
    return T + 0.5 * p.slider_mass * np.sum(v**2, axis=1)


def lagrange_torques(q, dq, ddq, p: QuadrotorParams) -> np.ndarray:
    """``d/dt dT/d(dq) - dT/dq`` by finite differences of :func:`energy`, shape (N, 3)."""
    e = np.eye(3)
    hv = 1e-3  # T is quadratic in dq: the central difference is exact up to rounding

    def momentum(qq, vv):
        return np.column_stack(
            [
                (energy(qq, vv + hv * e[i], p) - energy(qq, vv - hv * e[i], p)) / (2 * hv)
                for i in range(3)
            ]
        )

    ht = 1e-3

    def along(t):
        return momentum(q + dq * t + 0.5 * ddq * t**2, dq + ddq * t)

    dpdt = (along(-2 * ht) - 8 * along(-ht) + 8 * along(ht) - along(2 * ht)) / (12 * ht)
    hq = 1e-5
    dTdq = np.column_stack(
        [(energy(q + hq * e[k], dq, p) - energy(q - hq * e[k], dq, p)) / (2 * hq) for k in range(3)]
    )
    return dpdt - dTdq


def random_states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform([-1.0, -1.0, -math.pi], [1.0, 1.0, math.pi], size=(n, 3))
    return q, rng.normal(0, 2, size=(n, 3)), rng.normal(0, 5, size=(n, 3))


@pytest.mark.parametrize("params", [GIMBAL, SLIDER, BOTH], ids=["gimbal", "slider", "both"])
def test_torques_equal_the_lagrangian_of_the_energy(params):
    q, dq, ddq = random_states(60, 1)
    tau = inverse_dynamics(q, dq, ddq, params)
    ref = lagrange_torques(q, dq, ddq, params)
    assert_allclose(tau, ref, rtol=0, atol=1e-7 * np.abs(ref).max())


@pytest.mark.parametrize("params", [GIMBAL, SLIDER, BOTH], ids=["gimbal", "slider", "both"])
def test_inertia_matrix_is_the_energys_hessian(params):
    q, dq, _ = random_states(40, 2)
    assert_allclose(kinetic_energy(q, dq, params), energy(q, dq, params), rtol=1e-9)
    J = inertia_matrix(q, params)
    assert np.all(np.linalg.eigvalsh(J) > 0)


def test_gimbal_adds_its_moment_to_J33_only():
    q, _, _ = random_states(30, 3)
    rigid = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    delta = inertia_matrix(q, GIMBAL) - inertia_matrix(q, rigid)
    expected = np.zeros_like(delta)
    expected[:, 2, 2] = 0.35
    assert_allclose(delta, expected, atol=1e-15)


@pytest.mark.parametrize("params", [GIMBAL, SLIDER], ids=["gimbal", "slider"])
def test_no_constant_body_tensor_gives_the_payloads_J(params):
    """The best constant I in J(q) ~ W^T I W (least squares over the six entries) leaves a
    residual of several % of J: the vehicle is no rigid body."""
    q, _, _ = random_states(400, 4)
    q[:, :2] *= 0.5
    W = euler_rate_matrix(q)
    basis = []
    for r, s in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]:
        E = np.zeros((3, 3))
        E[r, s] = E[s, r] = 1.0
        basis.append(np.einsum("nri,rs,nsj->nij", W, E, W).reshape(-1))
    A = np.column_stack(basis)
    J = inertia_matrix(q, params).reshape(-1)
    coef, *_ = np.linalg.lstsq(A, J, rcond=None)
    assert np.abs(A @ coef - J).max() > 0.01 * np.abs(J).max()
    rigid = inertia_matrix(q, QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)).reshape(-1)
    coef, *_ = np.linalg.lstsq(A, rigid, rcond=None)  # the check itself can pass
    assert np.abs(A @ coef - rigid).max() < 1e-12


def test_payload_fields_are_validated():
    with pytest.raises(
        ValueError, match=r"QuadrotorParams\.gimbal_Iz must be a finite number >= 0"
    ):
        QuadrotorParams(gimbal_Iz=-0.1)
    with pytest.raises(ValueError, match=r"QuadrotorParams\.slider_mass must be a finite number"):
        QuadrotorParams(slider_mass=math.nan)
    with pytest.raises(ValueError, match=r"QuadrotorParams\.slider_z must be a finite number"):
        QuadrotorParams(slider_z=math.inf)
    assert QuadrotorParams().rigid and not GIMBAL.rigid and not SLIDER.rigid
