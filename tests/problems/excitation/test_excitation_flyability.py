"""Flyability against hand-computed rotor speeds (plus layout) and the model's rotor_speeds."""

from __future__ import annotations

import numpy as np
import pytest

from problems.excitation.flyability import flyability, squared_rotor_speeds
from problems.quadrotor.physics import Mixer, QuadrotorParams, inverse_dynamics, rotor_speeds

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
K, L = PARAMS.thrust_factor, 0.25
HOVER = PARAMS.mass * PARAMS.gravity / (4 * K)  # w^2 of each rotor at hover


def _roll_acceleration(ddphi: np.ndarray):
    """At q = 0, dq = 0: a pure roll acceleration (W = I, body torque x = Ix ddphi)."""
    n = ddphi.shape[0]
    z = np.zeros((n, 3))
    ddq = z.copy()
    ddq[:, 0] = ddphi
    return z, z, ddq


def test_hover_needs_the_same_speed_on_every_rotor():
    q, dq, ddq = _roll_acceleration(np.zeros(3))
    f = flyability(q, dq, ddq, PARAMS, Mixer())
    np.testing.assert_allclose(f.squared_speeds, HOVER, rtol=1e-12)
    assert f.fraction == 1.0 and f.violation == 0.0


def test_roll_authority_ends_where_rotor_4_would_push_down():
    # by hand (plus layout): w2^2 - w4^2 = Ix ddphi / (l k), w2^2 + w4^2 = U / (2 k), so
    # w4^2 = U / (4 k) - Ix ddphi / (2 l k) < 0 once Ix ddphi > m g l / 2
    limit = PARAMS.mass * PARAMS.gravity * L / 2 / PARAMS.Ix
    ddphi = np.array([0.5 * limit, 0.999 * limit, 1.001 * limit, 2.0 * limit])
    f = flyability(*_roll_acceleration(ddphi), PARAMS, Mixer(arm_length=L))
    np.testing.assert_array_equal(f.feasible, [True, True, False, False])
    w4 = HOVER - PARAMS.Ix * ddphi / (2 * L * K)
    np.testing.assert_allclose(f.squared_speeds[:, 3], w4, rtol=1e-10)
    assert f.fraction == 0.5
    np.testing.assert_allclose(f.violation, np.mean(np.maximum(0, -w4)) / HOVER, rtol=1e-10)


def test_a_longer_arm_flies_what_a_shorter_one_cannot():
    ddphi = np.array([1.2 * PARAMS.mass * PARAMS.gravity * L / 2 / PARAMS.Ix])
    assert not flyability(*_roll_acceleration(ddphi), PARAMS, Mixer(arm_length=L)).feasible[0]
    assert flyability(*_roll_acceleration(ddphi), PARAMS, Mixer(arm_length=2 * L)).feasible[0]


def test_a_rotor_speed_limit_makes_hover_infeasible_below_the_hover_speed():
    q, dq, ddq = _roll_acceleration(np.zeros(2))
    assert flyability(q, dq, ddq, PARAMS, Mixer(), max_rotor_speed=1.01 * HOVER**0.5).fraction == 1
    f = flyability(q, dq, ddq, PARAMS, Mixer(), max_rotor_speed=0.9 * HOVER**0.5)
    assert f.fraction == 0.0
    np.testing.assert_allclose(f.violation, (HOVER - 0.81 * HOVER) / HOVER, rtol=1e-10)


def test_plus_layout_matches_the_models_rotor_speeds_on_a_random_flight():
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.4, 0.4, (50, 3))
    dq, ddq = rng.normal(0, 1, (50, 3)), rng.normal(0, 5, (50, 3))
    tau = inverse_dynamics(q, dq, ddq, PARAMS)
    thrust = PARAMS.mass * PARAMS.gravity / (np.cos(q[:, 0]) * np.cos(q[:, 1]))
    from problems.quadrotor.physics import body_torques

    with pytest.warns(RuntimeWarning):  # some samples are infeasible: the model warns
        expected = rotor_speeds(thrust, body_torques(q, tau), PARAMS, L)
    got = squared_rotor_speeds(q, tau, PARAMS, Mixer(arm_length=L))
    np.testing.assert_allclose(got, expected.squared, rtol=1e-10, atol=1e-6)
    f = flyability(q, dq, ddq, PARAMS, Mixer(arm_length=L))
    np.testing.assert_array_equal(f.feasible, expected.feasible)
