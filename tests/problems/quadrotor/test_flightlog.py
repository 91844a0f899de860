"""Flight-log conversions, each tested by a round trip against the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from problems.quadrotor.physics.data import (
    ACCELERATION_COLUMNS,
    TORQUE_COLUMNS,
    DatasetError,
    dataset_arrays,
    simulate_dataset,
)
from problems.quadrotor.physics.derivatives import DerivativeSettings
from problems.quadrotor.physics.flightlog import (
    Mixer,
    derive_log,
    euler_rates,
    euler_to_quaternions,
    log_content,
    quaternions_to_euler,
    to_log_form,
)
from problems.quadrotor.physics.flightlog import body_rates as to_body_rates
from problems.quadrotor.physics.model import QuadrotorParams, euler_rate_matrix, mixer_matrix

UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
SAVGOL = DerivativeSettings("savgol", window=21, order=5)  # 0.2 s at 100 Hz


@pytest.fixture(scope="module")
def flight():
    return simulate_dataset("excitation", dt=0.01, duration=6.0, params=UNEQUAL)


def test_quaternions_round_trip_and_unwrap_psi():
    # the paper's flight turns psi from 0 to 2 pi: beyond pi it must come back unwrapped
    df = simulate_dataset("paper", dt=0.01)
    _, q, *_ = dataset_arrays(df)
    assert q[:, 2].max() > math.pi
    quat = euler_to_quaternions(q)
    assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-14)
    assert_allclose(quaternions_to_euler(quat), q, atol=1e-11)
    # the sign of a quaternion is arbitrary: -q is the same attitude
    assert_allclose(quaternions_to_euler(-quat), q, atol=1e-11)


def test_quaternion_convention_matches_the_models_body_rates(flight):
    # independent check of the Z-Y-X convention: the body rate from the rotation matrices,
    # skew(w) = R^T dR/dt by central differences, equals W(q) dq of the model
    from problems.quadrotor.physics.trajectory import make_trajectory

    traj = make_trajectory("excitation", 6.0)
    t = np.linspace(0.5, 5.5, 11)
    h = 1e-5
    q, dq, _ = traj.angles(t)
    R = Rotation.from_quat(euler_to_quaternions(q), scalar_first=True).as_matrix()
    Rp = Rotation.from_quat(
        euler_to_quaternions(traj.angles(t + h)[0]), scalar_first=True
    ).as_matrix()
    Rm = Rotation.from_quat(
        euler_to_quaternions(traj.angles(t - h)[0]), scalar_first=True
    ).as_matrix()
    S = np.einsum("nji,njk->nik", R, (Rp - Rm) / (2 * h))
    w_fd = np.column_stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]])
    assert_allclose(w_fd, np.einsum("nij,nj->ni", euler_rate_matrix(q), dq), atol=1e-8)


def test_body_rates_round_trip(flight):
    _, q, dq, _, _ = dataset_arrays(flight)
    assert_allclose(euler_rates(q, to_body_rates(q, dq)), dq, atol=1e-13)


def test_plus_mixer_is_the_models_and_x_is_it_turned_by_45_degrees():
    m = Mixer(arm_length=0.3, thrust_factor=2e-5, drag_factor=4e-7)
    params = QuadrotorParams(thrust_factor=2e-5, drag_factor=4e-7)
    assert_allclose(m.matrix(), mixer_matrix(params, 0.3))
    # X layout from first principles: rotor i at angle 45 + 90 (i - 1) degrees, thrust k w^2
    # along z_B: torque r x f = (y k w^2, -x k w^2, +-b w^2)
    angles = np.radians([45, 135, 225, 315])
    x, y = 0.3 * np.cos(angles), 0.3 * np.sin(angles)
    expected = np.array([[2e-5] * 4, y * 2e-5, -x * 2e-5, [4e-7, -4e-7, 4e-7, -4e-7]])
    assert_allclose(Mixer(0.3, 2e-5, 4e-7, "x").matrix(), expected, atol=1e-20)


@pytest.mark.parametrize("layout", ["plus", "x"])
def test_rotor_speeds_round_trip_to_generalised_torques(flight, layout):
    mixer = Mixer(layout=layout)
    log = to_log_form(flight, rates="euler", rotor_speeds=True, mixer=mixer, params=UNEQUAL)
    speeds = log[["w1", "w2", "w3", "w4"]].to_numpy()
    assert np.all(np.isfinite(speeds)) and np.all(speeds > 0)
    for c in ACCELERATION_COLUMNS:  # exact accelerations: no smoothing anywhere
        log[c] = flight[c]
    back = derive_log(log, SAVGOL, mixer)
    _, _, _, _, tau = dataset_arrays(flight)
    assert back.index.size == len(flight)
    assert_allclose(back.tau, tau, rtol=0, atol=1e-10 * np.abs(tau).max())


def test_body_rates_log_gives_the_simulators_rates_and_estimates_accelerations(flight):
    log = to_log_form(flight, rates="body")
    assert log_content(log).rates == "body"
    back = derive_log(log, SAVGOL)
    _, _, dq, ddq, _ = dataset_arrays(flight)
    assert_allclose(back.dq, dq[back.index], atol=1e-10)
    # accelerations by differentiating the exact rates once: the window's bias only
    assert np.max(np.abs(back.ddq - ddq[back.index])) < 2e-6 * np.abs(ddq).max()


def test_angles_only_log_estimates_rates_and_accelerations(flight):
    log = to_log_form(flight)
    assert list(log.columns) == ["t", "phi", "theta", "psi", *TORQUE_COLUMNS]
    back = derive_log(log, SAVGOL)
    _, q, dq, ddq, tau = dataset_arrays(flight)
    i = back.index
    assert i[0] == 10 and i[-1] == len(flight) - 11  # the window's half dropped at each end
    # noise-free angles: only the bias of a 0.2 s quintic window remains
    assert_allclose(back.q, q[i], atol=1e-6 * np.abs(q).max())
    assert_allclose(back.dq, dq[i], atol=1e-6 * np.abs(dq).max())
    assert_allclose(back.ddq, ddq[i], atol=5e-4 * np.abs(ddq).max())
    assert_allclose(back.tau, tau[i])


def test_quaternion_log_with_noise_is_the_euler_log_with_noise(flight):
    euler = derive_log(to_log_form(flight, angle_noise=1e-3, seed=3), SAVGOL)
    quat = derive_log(to_log_form(flight, angle_noise=1e-3, seed=3, quaternions=True), SAVGOL)
    assert_allclose(quat.q, euler.q, atol=1e-11)
    assert_allclose(quat.ddq, euler.ddq, atol=1e-6)
    noise = euler.q_measured - dataset_arrays(flight)[1][euler.index]
    assert 0.9e-3 < noise.std() < 1.1e-3


@pytest.mark.parametrize(
    ("drop", "add", "needle"),
    [
        ([], {"qw": 1.0}, "attitude given twice"),
        (["psi"], {}, "psi missing"),
        (["tau_phi", "tau_theta", "tau_psi"], {}, "no torques columns"),
        ([], {"altitude": 0.0}, "unexpected column(s) altitude"),
        (["t"], {}, "missing column 't'"),
    ],
)
def test_malformed_logs_are_named(flight, drop, add, needle):
    log = to_log_form(flight).drop(columns=drop)
    for k, v in add.items():
        log[k] = v
    with pytest.raises(DatasetError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        log_content(log, "my.csv")


def test_a_quaternion_that_is_not_unit_is_refused_with_its_row(flight):
    log = to_log_form(flight, quaternions=True)
    log.loc[7, "qw"] = 2.0
    with pytest.raises(DatasetError, match="row 7 has norm"):
        derive_log(log, SAVGOL)
