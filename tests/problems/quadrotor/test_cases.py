"""Identification cases: disjoint windows, test data inside the training range, noise in training only."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from problems.quadrotor.cases import (
    CASES,
    SINES,
    Flight,
    IdentificationCase,
    get_case,
    range_coverage,
)
from problems.quadrotor.physics.data import COLUMNS, TORQUE_COLUMNS, dataset_arrays
from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics


@pytest.fixture(scope="module")
def simulated():
    return {name: case.datasets() for name, case in CASES.items()}


def torques(df):
    return df[list(TORQUE_COLUMNS)].to_numpy()


def exact_torques(df, params):
    _, q, dq, ddq, _ = dataset_arrays(df)
    return inverse_dynamics(q, dq, ddq, params)


def test_the_registry_spans_inertias_excitations_and_noise():
    inertias = {(c.params.Ix, c.params.Iy, c.params.Iz) for c in CASES.values()}
    assert (0.6, 0.6, 0.6) in inertias and (0.5, 0.7, 0.9) in inertias and len(inertias) >= 3
    excitations = {(c.flight.trajectory, tuple(sorted(c.flight.options))) for c in CASES.values()}
    assert len(excitations) >= 3 and ("paper", ()) in excitations
    assert {c.noise > 0 for c in CASES.values()} == {True, False}
    assert 6 <= len(CASES) <= 12
    assert {c.params.rigid for c in CASES.values()} == {True, False}
    symptom = get_case("unequal-sines")
    assert (symptom.params.Ix, symptom.params.Iy, symptom.params.Iz) == (0.5, 0.7, 0.9)
    assert symptom.flight.trajectory == "excitation" and symptom.test_flight is None
    assert symptom.train_window[1] < symptom.test_window[0]  # train early, test later


@pytest.mark.parametrize("name", list(CASES))
def test_windows_are_disjoint_and_respected(simulated, name):
    case = CASES[name]
    train, test = simulated[name]
    assert list(train.columns) == list(COLUMNS) and list(test.columns) == list(COLUMNS)
    for df, (t0, t1) in ((train, case.train_window), (test, case.test_window)):
        t = df["t"].to_numpy()
        assert t[0] == pytest.approx(t0, abs=case.dt) and t[-1] == pytest.approx(t1, abs=case.dt)
        assert np.all((t >= t0 - 1e-9) & (t <= t1 + 1e-9))
        np.testing.assert_allclose(np.diff(t), case.dt, rtol=1e-9)
    if case.test_flight is None:
        assert train["t"].max() < test["t"].min()
    # no test sample repeats a training sample (same attitude and acceleration: same torques
    # up to the sign of the rates), e.g. through the default excitation's time symmetry; two
    # flights of the paper's manoeuvre differ except near the hover they both start from
    key = ["phi", "theta", "psi", "ddphi", "ddtheta", "ddpsi"]
    distance, _ = cKDTree(train[key].to_numpy()).query(test[key].to_numpy())
    if case.test_flight is None:
        assert distance.min() > 1e-3
    else:
        assert np.median(distance) > 1e-2
    assert train.attrs["case"]["part"] == "train" and test.attrs["case"]["part"] == "test"


@pytest.mark.parametrize("name", list(CASES))
def test_test_data_lie_in_the_training_range(simulated, name):
    train, test = simulated[name]
    coverage = range_coverage(train, test)
    assert coverage.max_excess <= 0.01  # at most 1 % of the training range outside it
    assert coverage.fraction_outside <= 0.02
    assert coverage.max_distance <= 0.1  # never far from a training sample
    if coverage.fraction_outside > 0:
        assert "outside the training range" in CASES[name].description


@pytest.mark.parametrize("name", list(CASES))
def test_noise_is_in_the_training_torques_only(simulated, name):
    case = CASES[name]
    train, test = simulated[name]
    np.testing.assert_allclose(torques(test), exact_torques(test, case.params), rtol=0, atol=1e-12)
    noise = torques(train) - exact_torques(train, case.params)
    if case.noise == 0:
        np.testing.assert_allclose(noise, 0.0, atol=1e-12)
        assert train.attrs["case"]["torque_noise_std"] == 0.0
    else:
        expected = case.noise * np.sqrt(np.mean(exact_torques(train, case.params) ** 2))
        assert train.attrs["case"]["torque_noise_std"] == pytest.approx(expected, rel=1e-12)
        # 3 x 401 draws: the sample std is within 10 % of the target, the mean near zero
        assert np.std(noise) == pytest.approx(expected, rel=0.1)
        assert abs(np.mean(noise)) < 4 * expected / np.sqrt(noise.size)
        assert test.attrs["case"]["torque_noise_std"] == 0.0


def test_the_seed_makes_the_noise_reproducible(simulated):
    case = get_case("unequal-sines-noisy")
    again_train, again_test = case.datasets()
    train, test = simulated[case.name]
    pd.testing.assert_frame_equal(again_train, train)
    pd.testing.assert_frame_equal(again_test, test)
    other_train, other_test = dataclasses.replace(case, seed=case.seed + 1).datasets()
    assert not np.allclose(torques(other_train), torques(train))
    pd.testing.assert_frame_equal(other_test, test)


def test_log_cases_give_noisy_angles_only():
    case = get_case("unequal-sines-angles")
    assert case.log_form and case.dt == 0.005
    log = case.training_log()
    train, _ = case.datasets()
    assert list(log.columns) == ["t", "phi", "theta", "psi", *TORQUE_COLUMNS]
    angle_error = (
        log[["phi", "theta", "psi"]].to_numpy() - train[["phi", "theta", "psi"]].to_numpy()
    )
    assert np.std(angle_error) == pytest.approx(1e-3, rel=0.05)
    np.testing.assert_array_equal(torques(log), torques(train))


def test_the_default_excitation_is_symmetric_in_time_about_25_s():
    # the reason test windows must not mirror training windows (see cases.SINES)
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    df = Flight("excitation", 50.0).simulate(0.5, params)
    forward, backward = df.iloc[:51], df.iloc[::-1].iloc[:51]
    for col in ("phi", "theta", "psi", "ddphi", "ddtheta", "ddpsi", *TORQUE_COLUMNS):
        np.testing.assert_allclose(forward[col].to_numpy(), backward[col].to_numpy(), atol=1e-9)
    np.testing.assert_allclose(forward["dphi"].to_numpy(), -backward["dphi"].to_numpy(), atol=1e-9)


def test_range_coverage_on_hand_made_data():
    u = np.linspace(0.0, 1.0, 11)
    phi, theta = (a.ravel() for a in np.meshgrid(u, 2 * u, indexing="ij"))
    train = pd.DataFrame({"phi": phi, "theta": theta})
    test = pd.DataFrame({"phi": [0.5, 1.1, 0.25], "theta": [1.0, 1.0, -0.1]})
    coverage = range_coverage(train, test)
    assert coverage.fraction_outside == pytest.approx(2 / 3)
    assert coverage.max_excess == pytest.approx(0.1)  # 0.1 of phi's range, 0.05 of theta's
    # normalised (theta / 2): nearest training points (0.5, 0.5) itself, (1.0, 0.5) at 0.1 and
    # (0.2 or 0.3, 0.0) at hypot(0.05, 0.05)
    assert coverage.max_distance == pytest.approx(0.1)
    inside = range_coverage(train, test.iloc[[0, 2]].assign(theta=[1.0, 0.1]))
    assert inside.fraction_outside == 0.0 and inside.max_excess == 0.0
    assert inside.max_distance == pytest.approx(np.hypot(0.05, 0.05))


def test_get_case_names_the_valid_cases():
    assert get_case("paper-flat") is CASES["paper-flat"]
    with pytest.raises(ValueError, match="unknown identification case 'nope'") as info:
        get_case("nope")
    for name in CASES:
        assert name in str(info.value)


def _case(**changes):
    base = {
        "name": "x",
        "description": "",
        "params": QuadrotorParams(),
        "flight": SINES,
        "dt": 0.1,
        "train_window": (0.0, 10.0),
        "test_window": (12.0, 20.0),
    }
    base.update(changes)
    return IdentificationCase(**base)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"test_window": (9.0, 20.0)}, r"test_window \(9.0, 20.0\) overlaps train_window"),
        ({"train_window": (0.0, 30.0)}, r"train_window must satisfy 0 <= t0 < t1 <= 27.0"),
        ({"train_window": (5.0, 5.0)}, "train_window must satisfy"),
        ({"test_window": 3.0}, r"test_window must be a pair \(t0, t1\)"),
        ({"noise": -0.1}, "noise must be a non-negative fraction; got -0.1"),
        ({"seed": -1}, "seed must be a non-negative int"),
        ({"dt": 0.0}, "dt must be a positive finite number; got 0.0"),
        ({"params": {"Ix": 1.0}}, "params must be a QuadrotorParams; got dict"),
        ({"flight": "excitation"}, "flight must be a Flight; got str"),
        ({"name": ""}, "name must be a non-empty string"),
    ],
)
def test_bad_cases_are_rejected_with_the_field_named(changes, message):
    with pytest.raises(ValueError, match=message):
        _case(**changes)


def test_a_different_test_flight_may_reuse_the_training_times():
    case = _case(test_flight=Flight("excitation", 10.0), test_window=(0.0, 10.0))
    assert case.test_window == (0.0, 10.0)
    with pytest.raises(ValueError, match="unknown trajectory 'loop'; valid trajectories are"):
        Flight("loop", 3.0)
    with pytest.raises(ValueError, match="duration must be a positive finite number"):
        Flight("paper", -1.0)
