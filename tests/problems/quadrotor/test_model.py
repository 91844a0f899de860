"""Tests of the ground-truth quadrotor model against independent computations.

References: the note's expanded entries of J (section 1), the Lagrangian form
tau = J ddq + (dJ/dt) dq - 1/2 d/dq (dq^T J dq) with dJ/dq by complex step, the power balance
dT/dt = tau . dq by finite differences, and the rotor mixer built from rotor positions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.physics.model import (
    DEFAULT_ARM_LENGTH,
    QuadrotorParams,
    body_torques,
    christoffel,
    coriolis_matrix,
    euler_rate_matrix,
    generalised_torques,
    inertia_matrix,
    inertia_matrix_gradient,
    inverse_dynamics,
    kinetic_energy,
    mixer_matrix,
    rotor_speeds,
    total_thrust,
)
from problems.quadrotor.physics.trajectory import rest_to_rest_trajectory

UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def expanded_J(q: np.ndarray, Ix: float, Iy: float, Iz: float) -> np.ndarray:
    """The note's expanded entries D_ij (works for complex q), shape (N, 3, 3)."""
    phi, theta = q[:, 0], q[:, 1]
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    D = np.zeros((q.shape[0], 3, 3), dtype=np.result_type(q, float))
    D[:, 0, 0] = Ix
    D[:, 0, 2] = D[:, 2, 0] = -Ix * st
    D[:, 1, 1] = Iy * cp**2 + Iz * sp**2
    D[:, 1, 2] = D[:, 2, 1] = (Iy - Iz) * cp * sp * ct
    D[:, 2, 2] = Ix * st**2 + Iy * sp**2 * ct**2 + Iz * cp**2 * ct**2
    return D


def complex_step_dJ(q: np.ndarray, p: QuadrotorParams, h: float = 1e-30) -> np.ndarray:
    """dD_ij/dq_k by complex step, shape (N, 3, 3, 3) indexed [n, i, j, k]."""
    out = np.empty((q.shape[0], 3, 3, 3))
    for k in range(3):
        qc = q.astype(complex)
        qc[:, k] += 1j * h
        out[:, :, :, k] = expanded_J(qc, p.Ix, p.Iy, p.Iz).imag / h
    return out


def lagrangian_torques(q, dq, ddq, p: QuadrotorParams) -> np.ndarray:
    """tau = J ddq + (dJ/dt) dq - 1/2 d/dq (dq^T J dq), independently of the model code."""
    J = expanded_J(q, p.Ix, p.Iy, p.Iz)
    dJ = complex_step_dJ(q, p)
    dJdt = np.einsum("nijk,nk->nij", dJ, dq)
    grad = np.einsum("ni,nijk,nj->nk", dq, dJ, dq)
    return np.einsum("nij,nj->ni", J, ddq) + np.einsum("nij,nj->ni", dJdt, dq) - 0.5 * grad


def random_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform([-1.2, -1.2, -math.pi], [1.2, 1.2, math.pi], size=(n, 3))
    return q, rng.normal(0, 2, size=(n, 3)), rng.normal(0, 5, size=(n, 3))


# ------------------------------------------------------------------ params


def test_params_defaults_are_the_papers():
    p = QuadrotorParams()
    assert (p.mass, p.gravity, p.thrust_factor, p.drag_factor) == (6.0, 9.81, 121.5e-6, 2.7e-6)
    assert (p.Ix, p.Iy, p.Iz) == (0.6, 0.6, 0.6)


@pytest.mark.parametrize(
    "field", ["mass", "gravity", "thrust_factor", "drag_factor", "Ix", "Iy", "Iz"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan, "1", True])
def test_params_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"QuadrotorParams\.{field} must be a positive finite"):
        QuadrotorParams(**{field: value})


# ------------------------------------------------------------------ inertia matrix


@pytest.mark.parametrize("params", [QuadrotorParams(), UNEQUAL])
def test_inertia_matrix_equals_note_entries_and_is_spd(params):
    q, _, _ = random_states(200, 1)
    J = inertia_matrix(q, params)
    assert J.shape == (200, 3, 3)
    assert_allclose(J, expanded_J(q, params.Ix, params.Iy, params.Iz), rtol=0, atol=1e-14)
    assert_allclose(J, J.transpose(0, 2, 1), rtol=0, atol=1e-15)
    eig = np.linalg.eigvalsh(J)
    assert np.all(eig > 0)
    # det J = Ix Iy Iz cos^2(theta): W has det cos(theta)
    assert_allclose(
        np.linalg.det(J), params.Ix * params.Iy * params.Iz * np.cos(q[:, 1]) ** 2, rtol=1e-10
    )


def test_inertia_matrix_gradient_matches_complex_step():
    q, _, _ = random_states(50, 2)
    assert_allclose(inertia_matrix_gradient(q, UNEQUAL), complex_step_dJ(q, UNEQUAL), atol=1e-14)


def test_single_state_is_accepted_and_bad_shapes_rejected():
    assert inertia_matrix(np.zeros(3)).shape == (1, 3, 3)
    with pytest.raises(ValueError, match=r"q must have shape \(N, 3\).*\(4, 2\)"):
        inertia_matrix(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="q, dq and ddq must have the same shape"):
        inverse_dynamics(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((2, 3)))


# ------------------------------------------------------------------ dynamics


@pytest.mark.parametrize(
    "params", [QuadrotorParams(), UNEQUAL, QuadrotorParams(Ix=0.2, Iy=1.3, Iz=0.45)]
)
def test_inverse_dynamics_equals_lagrangian_with_complex_step(params):
    q, dq, ddq = random_states(300, 3)
    tau = inverse_dynamics(q, dq, ddq, params)
    ref = lagrangian_torques(q, dq, ddq, params)
    assert_allclose(tau, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_christoffel_symmetric_and_coriolis_skew_property():
    q, dq, _ = random_states(100, 4)
    G = christoffel(q, UNEQUAL)
    assert_allclose(G, G.transpose(0, 1, 3, 2), atol=0)
    dJdt = np.einsum("nijk,nk->nij", complex_step_dJ(q, UNEQUAL), dq)
    N = dJdt - 2 * coriolis_matrix(q, dq, UNEQUAL)
    assert np.abs(N).max() > 1e-3  # not trivially zero
    assert_allclose(N + N.transpose(0, 2, 1), 0.0, atol=1e-13)


def test_paper_d223_index_slip_is_not_reproduced():
    """The note: the paper's "D_223" is G_233 here; G_223 is a different (nonzero) symbol."""
    q, _, _ = random_states(20, 5)
    G = christoffel(q, UNEQUAL)
    dJ = complex_step_dJ(q, UNEQUAL)
    G233 = 0.5 * (dJ[:, 1, 2, 2] + dJ[:, 1, 2, 2] - dJ[:, 2, 2, 1])
    G223 = 0.5 * (dJ[:, 1, 1, 2] + dJ[:, 1, 2, 1] - dJ[:, 1, 2, 1])
    assert_allclose(G[:, 1, 2, 2], G233, atol=1e-14)
    assert_allclose(G[:, 1, 1, 2], G223, atol=1e-14)


def test_power_balance_along_a_trajectory():
    """d/dt T = tau . dq along a rest-to-rest flight, T differentiated by 4th-order FD."""
    traj = rest_to_rest_trajectory()
    t = np.linspace(0.2, 2.8, 27)
    h = 1e-3

    def energy(tt):
        q, dq, _ = traj.angles(tt)
        return kinetic_energy(q, dq, UNEQUAL)

    dTdt = (energy(t - 2 * h) - 8 * energy(t - h) + 8 * energy(t + h) - energy(t + 2 * h)) / (
        12 * h
    )
    q, dq, ddq = traj.angles(t)
    power = np.einsum("ni,ni->n", inverse_dynamics(q, dq, ddq, UNEQUAL), dq)
    assert np.abs(power).max() > 0.1
    assert_allclose(power, dTdt, rtol=0, atol=1e-7 * np.abs(power).max())


def test_kinetic_energy_is_body_rate_energy():
    q, dq, _ = random_states(40, 6)
    w = np.einsum("nij,nj->ni", euler_rate_matrix(q), dq)
    ref = 0.5 * (UNEQUAL.Ix * w[:, 0] ** 2 + UNEQUAL.Iy * w[:, 1] ** 2 + UNEQUAL.Iz * w[:, 2] ** 2)
    assert_allclose(kinetic_energy(q, dq, UNEQUAL), ref, rtol=1e-13)


# ------------------------------------------------------------------ conversions


def test_body_and_generalised_torques_are_inverse_and_power_invariant():
    q, dq, ddq = random_states(60, 7)
    tau = inverse_dynamics(q, dq, ddq, UNEQUAL)
    tau_b = body_torques(q, tau)
    assert_allclose(generalised_torques(q, tau_b), tau, rtol=1e-12, atol=1e-12)
    w = np.einsum("nij,nj->ni", euler_rate_matrix(q), dq)
    assert_allclose(np.sum(tau_b * w, axis=1), np.sum(tau * dq, axis=1), rtol=1e-10, atol=1e-10)


def test_body_torques_equal_euler_equations():
    """tau_B = I dw/dt + w x (I w): Newton-Euler in the body frame, w by complex-free chain rule."""
    q, dq, ddq = random_states(30, 8)
    Id = np.array([UNEQUAL.Ix, UNEQUAL.Iy, UNEQUAL.Iz])
    W = euler_rate_matrix(q)
    w = np.einsum("nij,nj->ni", W, dq)
    # dW/dt by complex step of W along dq
    h = 1e-30
    qc = q + 1j * h * dq
    sp, cp, st, ct = np.sin(qc[:, 0]), np.cos(qc[:, 0]), np.sin(qc[:, 1]), np.cos(qc[:, 1])
    Wc = np.zeros((30, 3, 3), dtype=complex)
    Wc[:, 0, 0], Wc[:, 0, 2] = 1, -st
    Wc[:, 1, 1], Wc[:, 1, 2] = cp, sp * ct
    Wc[:, 2, 1], Wc[:, 2, 2] = -sp, cp * ct
    dw = np.einsum("nij,nj->ni", Wc.imag / h, dq) + np.einsum("nij,nj->ni", W, ddq)
    ref = Id * dw + np.cross(w, Id * w)
    assert_allclose(body_torques(q, inverse_dynamics(q, dq, ddq, UNEQUAL)), ref, atol=1e-11)


def test_body_torques_reject_gimbal_lock():
    q = np.array([[0.0, 0.0, 0.0], [0.1, math.pi / 2, 0.0]])
    with pytest.raises(ValueError, match=r"gimbal lock.*row 1"):
        body_torques(q, np.ones((2, 3)))


def test_total_thrust_rotated_back_gives_acceleration():
    """m a = R(q) (0, 0, U) - m g e_z with q from flatness."""
    traj = rest_to_rest_trajectory()
    t = np.linspace(0, 3, 31)
    acc = traj.position(t, 4)[2]
    q, _, _ = traj.angles(t)
    U = total_thrust(acc)
    p = QuadrotorParams()
    phi, theta, psi = q.T
    thrust_dir = np.column_stack(
        [
            np.cos(psi) * np.sin(theta) * np.cos(phi) + np.sin(psi) * np.sin(phi),
            np.sin(psi) * np.sin(theta) * np.cos(phi) - np.cos(psi) * np.sin(phi),
            np.cos(theta) * np.cos(phi),
        ]
    )
    assert_allclose(thrust_dir * U[:, None] / p.mass - [0, 0, p.gravity], acc, atol=1e-12)
    assert_allclose(total_thrust(np.zeros((1, 3))), [p.mass * p.gravity])


def _mix_from_geometry(omega_sq, p, l):
    """Thrust and body torques summed rotor by rotor from positions and spin directions."""
    pos = np.array([[l, 0, 0], [0, l, 0], [-l, 0, 0], [0, -l, 0]], dtype=float)
    spin = np.array([1, -1, 1, -1])  # +1: clockwise seen from above -> reaction +b w^2 about z
    f = p.thrust_factor * omega_sq  # (N, 4)
    force = np.zeros(omega_sq.shape + (3,))
    force[..., 2] = f
    torque = np.cross(pos[None], force).sum(axis=1)
    torque[:, 2] += (spin * p.drag_factor * omega_sq).sum(axis=1)
    return f.sum(axis=1), torque


def test_rotor_speeds_invert_the_mixer():
    p = QuadrotorParams()
    rng = np.random.default_rng(9)
    omega = rng.uniform(200, 500, size=(25, 4))
    U, tau_b = _mix_from_geometry(omega**2, p, 0.3)
    result = rotor_speeds(U, tau_b, p, arm_length=0.3)
    assert result.feasible.all()
    assert_allclose(result.speeds, omega, rtol=1e-10)
    assert_allclose(result.squared, omega**2, rtol=1e-10)
    M = mixer_matrix(p, 0.3)
    assert_allclose(M @ (omega[0] ** 2), np.r_[U[0], tau_b[0]], rtol=1e-12)
    assert DEFAULT_ARM_LENGTH == 0.25


def test_hover_rotor_speed():
    p = QuadrotorParams()
    r = rotor_speeds([p.mass * p.gravity], np.zeros((1, 3)), p)
    assert_allclose(r.speeds, math.sqrt(p.mass * p.gravity / (4 * p.thrust_factor)), rtol=1e-13)


def test_infeasible_rotor_speeds_are_reported():
    p = QuadrotorParams()
    U = np.array([58.86, 1.0, 58.86])
    tau_b = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [0.1, 0.0, 0.0]])
    with pytest.warns(RuntimeWarning, match=r"1 of 3 sample\(s\).*row 1"):
        r = rotor_speeds(U, tau_b, p)
    assert r.feasible.tolist() == [True, False, True]
    assert np.isnan(r.speeds[1]).any() and not np.isnan(r.speeds[[0, 2]]).any()
    assert (r.squared[1] < 0).any()
    with pytest.raises(ValueError, match=r"negative squared rotor speed.*row 1"):
        rotor_speeds(U, tau_b, p, strict=True)


def test_rotor_speeds_bad_inputs():
    with pytest.raises(ValueError, match=r"arm_length must be a positive finite number.*-1"):
        rotor_speeds([1.0], np.zeros((1, 3)), arm_length=-1)
    with pytest.raises(ValueError, match=r"thrust must have shape \(2,\)"):
        rotor_speeds([1.0], np.zeros((2, 3)))
