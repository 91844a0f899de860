"""Flight logs that parse but are wrong are refused, naming the cause, or repaired (issue 26).

Each case is one of the second probe's attacks: a wrapped yaw, degrees, theta beyond pi/2, ``t``
in milliseconds, a 2 s dropout, a negative rotor speed, a huge log, NaN / inf / text cells and a
quaternion of norm 1.01 under ``--derivatives auto``, and np.float64 reprs in messages.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.derivative_choice import prepare_log
from problems.quadrotor.physics.data import DatasetError, simulate_dataset
from problems.quadrotor.physics.derivatives import DerivativeSettings
from problems.quadrotor.physics.flightlog import derive_log, to_log_form
from problems.quadrotor.physics.log_checks import MAX_LOG_ROWS

SAVGOL = DerivativeSettings("savgol", window=21, order=5)
AUTO = DerivativeSettings("auto")


@pytest.fixture(scope="module")
def flight():
    return simulate_dataset("excitation", dt=0.01, duration=6.0)


@pytest.fixture(scope="module")
def log(flight):
    return to_log_form(flight, angle_noise=1e-4, seed=3)


def _refused(log, needle, settings=SAVGOL):
    with pytest.raises(DatasetError) as err:
        prepare_log(log, settings, source="flight.csv")
    message = str(err.value)
    assert message.startswith("flight.csv: ") and needle in message, message
    assert "np.float64" not in message and "\n" not in message
    return message


def test_a_yaw_wrapped_to_plus_minus_pi_is_unwrapped(log):
    shifted = log.assign(psi=log["psi"] + 3.0)  # the yaw crosses +pi; J(q) does not depend on psi
    wrapped = shifted.assign(psi=np.angle(np.exp(1j * shifted["psi"])))
    assert np.abs(np.diff(wrapped["psi"])).max() > 6  # it really wraps
    expected = derive_log(shifted, SAVGOL)
    got = derive_log(wrapped, SAVGOL)
    assert_allclose(got.ddq, expected.ddq, atol=1e-9)
    assert_allclose(got.dq, expected.dq, atol=1e-9)
    assert_allclose(np.cos(got.q - expected.q), 1.0, atol=1e-12)


@pytest.mark.parametrize("settings", [SAVGOL, AUTO], ids=["savgol", "auto"])
def test_angles_in_degrees_are_refused_with_a_hint(log, settings):
    degrees = log.assign(**{c: np.degrees(log[c]) for c in ("phi", "theta", "psi")})
    _refused(degrees, "are the angles in degrees?", settings)


def test_theta_beyond_half_pi_is_refused(log):
    theta = log["theta"].to_numpy().copy()
    theta[40] = 1.6
    message = _refused(log.assign(theta=theta), "column 'theta' is 1.6 at row 40, beyond pi/2")
    assert "degrees" in message


def test_a_roll_through_pi_is_refused(log):
    phi = log["phi"].to_numpy().copy()
    phi[50:] = np.angle(np.exp(1j * (phi[50:] + 3.1)))
    _refused(log.assign(phi=phi), "column 'phi' jumps")


@pytest.mark.parametrize("settings", [SAVGOL, AUTO], ids=["savgol", "auto"])
def test_t_in_milliseconds_is_refused_with_a_hint(log, settings):
    _refused(log.assign(t=log["t"] * 1000), "is t in milliseconds", settings)


def test_a_two_second_dropout_is_reported(log):
    gap = log[(log["t"] < 2.0) | (log["t"] >= 4.0)].reset_index(drop=True)
    message = _refused(gap, "a gap of 2.01 s in column 't' after row 199 (t = 1.99)")
    assert "cut the log at the gap" in message


def test_a_negative_rotor_speed_is_refused(flight):
    rotors = to_log_form(flight, rotor_speeds=True)
    w2 = rotors["w2"].to_numpy().copy()
    w2[10] = -5000.0
    _refused(rotors.assign(w2=w2), "column 'w2' is -5000 rad/s at row 10")


def test_a_log_with_too_many_rows_is_refused_before_any_work():
    n = MAX_LOG_ROWS + 1
    huge = pd.DataFrame({"t": np.arange(n) * 0.005, "phi": 0.0, "theta": 0.0, "psi": 0.0})
    huge = huge.assign(tau_phi=0.0, tau_theta=0.0, tau_psi=0.0)
    _refused(huge, f"has {n} rows; a flight log may have at most {MAX_LOG_ROWS}", AUTO)


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        (lambda df: df.assign(tau_phi=df["tau_phi"].where(df.index != 30)), "non-finite"),
        (lambda df: df.assign(theta=df["theta"].where(df.index != 30, np.inf)), "non-finite"),
        (lambda df: df.assign(psi=df["psi"].astype(object).where(df.index != 30, "x")), "numeric"),
    ],
    ids=["nan", "inf", "text"],
)
def test_auto_names_the_bad_cell_not_no_estimation_applies(log, damage, needle):
    message = _refused(damage(log), needle, AUTO)
    assert "no derivative estimation applies" not in message


def test_auto_names_a_quaternion_of_norm_1_01(flight):
    quaternions = to_log_form(flight, quaternions=True)
    quaternions.loc[30, ["qw", "qx", "qy", "qz"]] *= 1.01
    message = _refused(quaternions, "at row 30 has norm 1.01", AUTO)
    assert "no derivative estimation applies" not in message


def test_times_in_messages_are_python_values(log):
    t = log["t"].to_numpy().copy()
    t[20] = t[19]
    _refused(log.assign(t=t), f"row 20 has t = {float(t[20])!r} after t = {float(t[19])!r}")


def _args(**kw):
    from problems.quadrotor.physics.flightlog import Mixer

    d = Mixer()
    defaults = dict(
        derivatives=None,
        max_samples=3000,
        arm_length=d.arm_length,
        thrust_factor=d.thrust_factor,
        drag_factor=d.drag_factor,
        layout=d.layout,
    )
    return argparse.Namespace(**{**defaults, **kw})


def test_a_savgol_window_is_the_same_time_span_on_a_test_log_at_another_rate(tmp_path):
    """The training log's window (0.2 s at 200 Hz: 41 samples) smooths a 50 Hz test log over
    0.2 s too (11 samples), not over 41 samples (0.8 s): comparable errors at both rates."""
    from experiments._flight_data import load_flight_data

    fine = simulate_dataset("excitation", dt=0.005, duration=8.0)
    train_path, test_paths = tmp_path / "train.csv", {}
    to_log_form(fine, angle_noise=2e-4, seed=1).to_csv(train_path, index=False)
    for step, hz in ((1, 200), (4, 50)):
        path = tmp_path / f"test{hz}.csv"
        rows = fine.iloc[::step].reset_index(drop=True)
        to_log_form(rows, angle_noise=2e-4, seed=2).to_csv(path, index=False)
        test_paths[hz] = (path, rows)
    window = DerivativeSettings("savgol", window=41, order=5)
    flight = load_flight_data(train_path, _args(derivatives=window))
    # as identify does for --validate
    settings = DerivativeSettings.from_dict(flight.derivatives).in_seconds(flight.derivatives["dt"])
    errors = {}
    for hz, (path, rows) in test_paths.items():
        test = load_flight_data(path, _args(), settings).dataset
        exact = rows.set_index(rows["t"].round(9))
        truth = exact.loc[test["t"].round(9), ["ddphi", "ddtheta", "ddpsi"]].to_numpy()
        got = test[["ddphi", "ddtheta", "ddpsi"]].to_numpy()
        errors[hz] = np.linalg.norm(got - truth) / np.linalg.norm(truth)
    assert math.isclose(errors[50], errors[200], rel_tol=0.5), errors
