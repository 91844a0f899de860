"""Trajectory and flatness tests against independent computations.

References: the note's closed-form crackle profile (section 2) evaluated in complex arithmetic,
a rest-to-rest polynomial solved from its 12 boundary conditions, the note's flatness formulas,
derivatives by the Cauchy integral formula (trapezoidal rule on a circle in the complex t-plane,
spectrally accurate) and by central finite differences.
"""

from __future__ import annotations

import math
from fractions import Fraction
from math import factorial

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.physics.trajectory import (
    TRAJECTORIES,
    CrackleProfile,
    ExcitationTrajectory,
    RestToRestProfile,
    Trajectory,
    excitation_trajectory,
    flatness_attitude,
    make_trajectory,
    paper_trajectory,
    rest_to_rest_trajectory,
    sample_times,
)

G_EARTH = 9.81


def cauchy_derivatives(f, t0: np.ndarray, kmax: int, radius: float = 0.05, m: int = 64):
    """d^k f / dt^k (t0) for k = 0..kmax, shape (kmax + 1, N, ...), f analytic near t0."""
    roots = np.exp(2j * np.pi * np.arange(m) / m)
    values = f(t0[:, None] + radius * roots[None, :])  # (N, m, ...)
    extra = values.ndim - 2
    out = []
    for k in range(kmax + 1):
        weights = roots ** (-k)
        weights = weights.reshape((1, m) + (1,) * extra)
        out.append((values * weights).mean(axis=1).real * factorial(k) / radius**k)
    return np.stack(out)


def crackle_position(t, T=3.0):
    """The note's r(t), complex-capable, with G such that r(T) = 1 and w = 2 pi / T."""
    w = 2 * np.pi / T

    def unit(s):
        return s**5 / 120 - np.sin(w * s) / w**5 + s / w**4 - s**3 / (6 * w**2)

    return unit(t) / unit(T)


def rest_to_rest_coefficients() -> np.ndarray:
    """Degree-11 S(s) from S(0) = 0, S(1) = 1, S^(k)(0) = S^(k)(1) = 0, k = 1..5.

    Solved exactly in rational arithmetic (Gauss-Jordan on Fractions): the system is too
    ill-conditioned for a float solve to give the coefficients to rounding.
    """
    A = [[Fraction(0)] * 13 for _ in range(12)]
    for k in range(6):
        A[k][k] = Fraction(factorial(k))  # S^(k)(0) = k! c_k
        for n in range(k, 12):  # S^(k)(1) = sum n!/(n-k)! c_n
            A[6 + k][n] = Fraction(factorial(n), factorial(n - k))
    A[6][12] = Fraction(1)
    for col in range(12):
        pivot = next(r for r in range(col, 12) if A[r][col] != 0)
        A[col], A[pivot] = A[pivot], A[col]
        A[col] = [v / A[col][col] for v in A[col]]
        for r in range(12):
            if r != col and A[r][col] != 0:
                A[r] = [a - A[r][col] * b for a, b in zip(A[r], A[col], strict=True)]
    return np.array([float(row[12]) for row in A])


def rest_to_rest_position(t, T=3.0):
    c = rest_to_rest_coefficients()
    s = t / T
    return sum(ck * s**k for k, ck in enumerate(c))


def note_attitude(acc, psi):
    """The note's corrected eq. 19 (complex-capable): acc (..., 3), psi (...)."""
    ax, ay, az = acc[..., 0], acc[..., 1], acc[..., 2] + G_EARTH
    norm = np.sqrt(ax**2 + ay**2 + az**2)
    phi = np.arcsin((ax * np.sin(psi) - ay * np.cos(psi)) / norm)
    theta = np.arctan((ax * np.cos(psi) + ay * np.sin(psi)) / az)
    return np.stack([phi, theta, psi], axis=-1)


# ---------------------------------------------------------------- closed-form accelerations


def crackle_acceleration(t, T=3.0):
    w = 2 * np.pi / T

    def unit(s):
        return s**5 / 120 - np.sin(w * s) / w**5 + s / w**4 - s**3 / (6 * w**2)

    return (t**3 / 6 + np.sin(w * t) / w**3 - t / w**2) / unit(T)


def rest_to_rest_acceleration(t, T=3.0):
    c = rest_to_rest_coefficients()
    s = t / T
    return sum(ck * k * (k - 1) * s ** (k - 2) for k, ck in enumerate(c) if k >= 2) / T**2


def flat_attitude_of(acceleration, position):
    def f(z):
        a = acceleration(z)
        acc = np.stack([a, a, a], axis=-1)
        return note_attitude(acc, 2 * np.pi * position(z))

    return f


# ---------------------------------------------------------------- profiles


def test_sample_times_paper_grid():
    t = sample_times(3.0, 0.01)
    assert t.shape == (301,)
    assert t[0] == 0.0 and t[-1] == 3.0
    assert_allclose(np.diff(t), 0.01, rtol=1e-9)
    assert sample_times(1.0, 0.3).tolist() == pytest.approx([0.0, 0.3, 0.6, 0.9])


@pytest.mark.parametrize(
    ("duration", "dt"), [(0.0, 0.01), (3.0, 0.0), (3.0, -1.0), (math.nan, 0.1)]
)
def test_sample_times_rejects_bad_values(duration, dt):
    with pytest.raises(ValueError, match="must be a positive finite number"):
        sample_times(duration, dt)


def test_crackle_profile_matches_note_and_end_conditions():
    prof = CrackleProfile()
    t = np.linspace(0, 3, 61)
    d = prof.derivatives(t, 7)
    assert d.shape == (8, 61)
    assert_allclose(d[0], crackle_position(t), rtol=1e-13, atol=1e-15)
    assert_allclose(d[2], crackle_acceleration(t), rtol=1e-12, atol=1e-15)
    w = 2 * np.pi / 3
    assert_allclose(d[5], prof.gain * (1 - np.cos(w * t)), rtol=1e-13, atol=1e-15)
    assert_allclose(d[6], prof.gain * w * np.sin(w * t), atol=1e-13)
    assert_allclose(d[7], prof.gain * w**2 * np.cos(w * t), atol=1e-13)
    assert_allclose(d[:6, 0], 0.0, atol=1e-15)  # starts at rest in derivatives 0..5
    assert d[0, -1] == pytest.approx(1.0, abs=1e-14)
    assert d[1, -1] > 0.1  # ends moving: the paper's profile is not rest-to-rest


def test_crackle_profile_derivative_chain_against_cauchy():
    prof = CrackleProfile(duration=2.0, omega=4.0)
    t = np.linspace(0, 2, 9)
    d = prof.derivatives(t, 6)
    ref = cauchy_derivatives(lambda z: prof.gain * _unit_crackle(z, 4.0), t, 6, radius=0.5)
    assert_allclose(d, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    assert prof.derivatives(np.array([2.0]), 0)[0, 0] == pytest.approx(1.0, abs=1e-13)


def _unit_crackle(s, w):
    return s**5 / 120 - np.sin(w * s) / w**5 + s / w**4 - s**3 / (6 * w**2)


def test_crackle_profile_rejects_bad_parameters():
    with pytest.raises(ValueError, match=r"duration must be a positive finite number; got -1"):
        CrackleProfile(duration=-1)
    with pytest.raises(ValueError, match="omega must be a positive finite number"):
        CrackleProfile(omega=0.0)
    with pytest.raises(ValueError, match="max_order must be a non-negative integer"):
        CrackleProfile().derivatives(np.zeros(2), -1)


def test_rest_to_rest_profile_end_conditions_and_derivatives():
    prof = RestToRestProfile(duration=3.0)
    ends = prof.derivatives(np.array([0.0, 3.0]), 5)
    assert_allclose(ends[0], [0.0, 1.0], atol=1e-14)
    assert_allclose(ends[1:], 0.0, atol=1e-12)
    t = np.linspace(0.1, 2.9, 15)
    d = prof.derivatives(t, 5)
    ref = cauchy_derivatives(rest_to_rest_position, t, 5, radius=0.5)
    for k in range(6):
        assert_allclose(d[k], ref[k], rtol=1e-8, atol=1e-9 * np.abs(ref[k]).max())
    # outside [0, T] the vehicle holds its end pose
    out = prof.derivatives(np.array([-1.0, 4.0]), 3)
    assert_allclose(out[0], [0.0, 1.0])
    assert_allclose(out[1:], 0.0)
    # monotone position
    assert np.all(np.diff(prof.derivatives(np.linspace(0, 3, 301), 0)[0]) > 0)


def test_profiles_satisfy_the_protocol():
    from problems.quadrotor.physics.trajectory import ScalarProfile

    assert isinstance(CrackleProfile(), ScalarProfile)
    assert isinstance(RestToRestProfile(), ScalarProfile)
    for name in TRAJECTORIES:
        assert isinstance(make_trajectory(name), Trajectory)


# ---------------------------------------------------------------- flatness


@pytest.mark.parametrize(
    ("make", "acceleration", "position"),
    [
        (paper_trajectory, crackle_acceleration, crackle_position),
        (rest_to_rest_trajectory, rest_to_rest_acceleration, rest_to_rest_position),
    ],
    ids=["paper", "rest-to-rest"],
)
def test_flat_angles_and_derivatives_match_cauchy_reference(make, acceleration, position):
    traj = make()
    t = np.linspace(0.05, 2.95, 30) if make is rest_to_rest_trajectory else np.linspace(0, 3, 31)
    q, dq, ddq = traj.angles(t)
    ref = cauchy_derivatives(flat_attitude_of(acceleration, position), t, 2, radius=0.04)
    assert_allclose(q, ref[0], rtol=1e-12, atol=1e-13)
    assert_allclose(dq, ref[1], rtol=1e-10, atol=1e-10 * np.abs(ref[1]).max())
    assert_allclose(ddq, ref[2], rtol=1e-9, atol=1e-9 * np.abs(ref[2]).max())


def test_paper_trajectory_end_conditions():
    traj = paper_trajectory()
    t = np.array([0.0, 3.0])
    pos = traj.position(t, 4)
    assert_allclose(pos[0, 0], 0.0, atol=1e-15)
    assert_allclose(pos[0, 1], [1.0, 1.0, 1.0], atol=1e-14)
    assert_allclose(traj.yaw(t, 0)[0], [0.0, 2 * np.pi], atol=1e-13)
    q, dq, ddq = traj.angles(t)
    assert_allclose(q[0], 0.0, atol=1e-15)
    assert_allclose(dq[0], 0.0, atol=1e-15)
    assert_allclose(ddq[0], 0.0, atol=1e-15)
    assert q[1, 2] == pytest.approx(2 * np.pi)


def test_rest_to_rest_attitude_is_level_and_still_at_both_ends():
    q, dq, ddq = rest_to_rest_trajectory().angles(np.array([0.0, 3.0]))
    assert_allclose(q[:, :2], 0.0, atol=1e-12)
    assert_allclose(q[:, 2], [0.0, 2 * np.pi], atol=1e-12)
    assert_allclose(dq, 0.0, atol=1e-11)
    assert_allclose(ddq, 0.0, atol=1e-10)


@pytest.mark.parametrize("name", ["paper", "rest-to-rest", "excitation"])
def test_angle_derivatives_against_finite_differences(name):
    traj = make_trajectory(name)
    t = np.linspace(0.3, traj.duration - 0.3, 20)
    h = 1e-4
    q_p, dq_p, _ = traj.angles(t + h)
    q_m, dq_m, _ = traj.angles(t - h)
    _, dq, ddq = traj.angles(t)
    assert_allclose((q_p - q_m) / (2 * h), dq, rtol=0, atol=1e-6 * (1 + np.abs(dq).max()))
    assert_allclose((dq_p - dq_m) / (2 * h), ddq, rtol=0, atol=1e-6 * (1 + np.abs(ddq).max()))


def test_flatness_angles_rotate_thrust_back_to_commanded_acceleration():
    """R(phi, theta, psi) e_z |n| - g e_z = (ddx, ddy, ddz), R = Rz(psi) Ry(theta) Rx(phi)."""
    rng = np.random.default_rng(11)
    n = 200
    p = np.zeros((5, n, 3))
    p[2] = rng.normal(0, 3, size=(n, 3))
    p[3] = rng.normal(0, 1, size=(n, 3))
    p[4] = rng.normal(0, 1, size=(n, 3))
    yaw = rng.normal(0, 2, size=(3, n))
    q, _, _ = flatness_attitude(p, yaw, G_EARTH)
    phi, theta, psi = q.T
    assert_allclose(psi, yaw[0])

    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        R = np.zeros((a.size, 3, 3))
        i, j = [(1, 2), (0, 2), (0, 1)][axis]
        R[:, axis, axis] = 1
        R[:, i, i] = R[:, j, j] = c
        R[:, i, j], R[:, j, i] = (-s, s) if axis != 1 else (s, -s)
        return R

    R = rot(2, psi) @ rot(1, theta) @ rot(0, phi)
    thrust = np.linalg.norm(p[2] + [0, 0, G_EARTH], axis=1)
    acc = R[:, :, 2] * thrust[:, None] - [0, 0, G_EARTH]
    assert_allclose(acc, p[2], atol=1e-12)


def test_flatness_derivatives_for_random_jets_match_cauchy():
    """Random polynomial flat outputs: exact jets vs Cauchy derivatives of eq. 19."""
    rng = np.random.default_rng(12)
    ca = rng.normal(0, 1, size=(3, 3))  # acc_i(t) = ca[i,0] + ca[i,1] t + ca[i,2] t^2
    cy = rng.normal(0, 1, size=3)  # psi(t) = cy0 + cy1 t + cy2 t^2
    t = np.linspace(-0.5, 0.5, 11)
    p = np.zeros((5, t.size, 3))
    for i in range(3):
        p[2, :, i] = ca[i, 0] + ca[i, 1] * t + ca[i, 2] * t**2
        p[3, :, i] = ca[i, 1] + 2 * ca[i, 2] * t
        p[4, :, i] = 2 * ca[i, 2]
    yaw = np.stack([cy[0] + cy[1] * t + cy[2] * t**2, cy[1] + 2 * cy[2] * t, 2 * cy[2] + 0 * t])
    q, dq, ddq = flatness_attitude(p, yaw, G_EARTH)

    def f(z):
        acc = np.stack([ca[i, 0] + ca[i, 1] * z + ca[i, 2] * z**2 for i in range(3)], axis=-1)
        return note_attitude(acc, cy[0] + cy[1] * z + cy[2] * z**2)

    ref = cauchy_derivatives(f, t, 2, radius=0.05)
    assert_allclose(q, ref[0], atol=1e-13)
    assert_allclose(dq, ref[1], atol=1e-10)
    assert_allclose(ddq, ref[2], atol=1e-8)


def test_flatness_attitude_rejects_free_fall():
    p = np.zeros((5, 3, 3))
    p[2, 1, 2] = -G_EARTH  # sample 1: ddz = -g, no thrust
    with pytest.raises(ValueError, match=r"vanishes \(free fall\).*first at sample 1"):
        flatness_attitude(p, np.zeros((3, 3)), G_EARTH)


def test_sample_times_refuses_absurd_sizes():
    with pytest.raises(ValueError, match=r"dt = 1e-09 is too small for duration = 3.0: 3000000001"):
        sample_times(3.0, 1e-9)


def test_flatness_attitude_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"position_derivatives must have shape \(K >= 5, N, 3\)"):
        flatness_attitude(np.zeros((3, 4, 3)), np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"yaw_derivatives must have shape \(K >= 3, 4\)"):
        flatness_attitude(np.zeros((5, 4, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match="gravity must be a positive finite number"):
        flatness_attitude(np.zeros((5, 4, 3)), np.zeros((3, 4)), gravity=0)


# ---------------------------------------------------------------- excitation


def test_excitation_trajectory_is_its_sum_of_sines():
    traj = excitation_trajectory(
        duration=5.0,
        amplitudes=((0.4,), (0.1, 0.2), (1.0,)),
        frequencies=((0.5,), (0.3, 0.9), (0.2,)),
        phases=((0.3,), (0.0, 1.0), (0.0,)),
    )
    t = np.linspace(0, 5, 51)
    q, dq, ddq = traj.angles(t)
    w = 2 * np.pi
    assert_allclose(q[:, 0], 0.4 * np.sin(w * 0.5 * t + 0.3), atol=1e-15)
    assert_allclose(
        q[:, 1], 0.1 * np.sin(w * 0.3 * t) + 0.2 * np.sin(w * 0.9 * t + 1.0), atol=1e-15
    )
    assert_allclose(dq[:, 0], 0.4 * w * 0.5 * np.cos(w * 0.5 * t + 0.3), atol=1e-14)
    assert_allclose(ddq[:, 2], -1.0 * (w * 0.2) ** 2 * np.sin(w * 0.2 * t), atol=1e-13)


def test_yaw_ramp_adds_r_t_to_psi_and_r_to_its_rate():
    sines = dict(amplitudes=((0.2,), (0.1,), (0.3,)), frequencies=((0.4,), (0.6,), (0.25,)))
    ramped = excitation_trajectory(duration=4.0, yaw_rate=2.5, **sines)
    t = np.linspace(0, 4, 41)
    q, dq, ddq = ramped.angles(t)
    w = 2 * np.pi * 0.25
    assert_allclose(q[:, 2], 0.3 * np.sin(w * t) + 2.5 * t, atol=1e-14)
    assert_allclose(dq[:, 2], 0.3 * w * np.cos(w * t) + 2.5, atol=1e-14)
    assert_allclose(ddq[:, 2], -0.3 * w**2 * np.sin(w * t), atol=1e-14)
    # central differences of the ramped motion (the ramp is exact in them)
    h = 1e-4
    inner = t[1:-1]
    (q_p, dq_p, _), (q_m, dq_m, _) = ramped.angles(inner + h), ramped.angles(inner - h)
    assert_allclose((q_p - q_m) / (2 * h), dq[1:-1], rtol=0, atol=1e-7)
    assert_allclose((dq_p - dq_m) / (2 * h), ddq[1:-1], rtol=0, atol=1e-6)
    # phi and theta do not see the ramp, bit for bit
    plain = excitation_trajectory(duration=4.0, **sines).angles(t)
    for ours, theirs in zip((q, dq, ddq), plain, strict=True):
        np.testing.assert_array_equal(ours[:, :2], theirs[:, :2])
    np.testing.assert_array_equal(ddq, plain[2])


def test_a_zero_yaw_rate_is_the_former_trajectory_bit_for_bit():
    t = sample_times(10.0, 0.02)
    default = ExcitationTrajectory().angle_derivatives(t, 3)
    explicit = ExcitationTrajectory(yaw_rate=0.0).angle_derivatives(t, 3)
    np.testing.assert_array_equal(default, explicit)
    # the former motion, without the ramp's code path: the sum of sines alone
    traj = ExcitationTrajectory()
    for i in range(3):
        a, f, p = (np.asarray(v[i]) for v in (traj.amplitudes, traj.frequencies, traj.phases))
        w = 2 * np.pi * f
        assert_allclose(default[0, :, i], np.sin(np.outer(t, w) + p) @ a, rtol=0, atol=1e-15)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1", True, None])
def test_a_bad_yaw_rate_is_named(bad):
    with pytest.raises(ValueError, match=r"^yaw_rate must be a finite number; got"):
        ExcitationTrajectory(yaw_rate=bad)


def test_default_excitation_covers_the_phi_theta_plane():
    traj = ExcitationTrajectory()
    q, _, _ = traj.angles(sample_times(traj.duration, 0.01))
    assert_allclose(q[0], 0.0, atol=1e-15)
    assert np.abs(q[:, :2]).max() <= 0.5 + 1e-12
    hist, _, _ = np.histogram2d(q[:, 0], q[:, 1], bins=4, range=[[-0.5, 0.5], [-0.5, 0.5]])
    assert (hist > 0).sum() >= 12  # at least 12 of the 16 cells visited


def test_excitation_rejects_bad_inputs():
    with pytest.raises(ValueError, match=r"amplitudes must be three sequences"):
        ExcitationTrajectory(amplitudes=((0.1,), (0.1,)))
    with pytest.raises(ValueError, match=r"equal lengths.*phi|phi.*equal lengths"):
        ExcitationTrajectory(
            amplitudes=((0.1, 0.2), (0.1, 0.2), (1.0, 0.5)),
            frequencies=((0.3,), (0.4, 0.5), (0.1, 0.2)),
        )
    with pytest.raises(ValueError, match="frequencies must be positive"):
        ExcitationTrajectory(frequencies=((-0.3, 0.7), (0.4, 0.9), (0.1, 0.5)))
    with pytest.raises(ValueError, match=r"amplitudes\[0\] must be a non-empty sequence of finite"):
        ExcitationTrajectory(amplitudes=((math.nan, 0.2), (0.3, 0.2), (1.0, 0.5)))


# ---------------------------------------------------------------- registry


def test_make_trajectory_errors_name_the_problem():
    with pytest.raises(
        ValueError,
        match=r"unknown trajectory 'loop'; valid trajectories are 'excitation', 'paper', 'rest-to-rest'",
    ):
        make_trajectory("loop")
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['speed'\] for trajectory 'paper'"):
        make_trajectory("paper", speed=2)
    with pytest.raises(ValueError, match="duration must be a positive finite number; got 0"):
        make_trajectory("rest-to-rest", duration=0)


def test_make_trajectory_duration_and_options():
    assert make_trajectory("paper").duration == 3.0
    assert make_trajectory("excitation").duration == 10.0
    traj = make_trajectory("paper", duration=4.0, omega=2.0)
    assert traj.duration == 4.0 and traj.profile.omega == 2.0
    assert traj.position(np.array([4.0]), 0)[0, 0, 0] == pytest.approx(1.0)
