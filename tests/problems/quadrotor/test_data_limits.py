"""Silent nonsense in training data is refused, with plain numbers in the messages, and a
problem's fingerprint identifies its data and options (issue 11, items 3, 7 and 10)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.quadrotor.physics.data import (
    MAX_ANGLE,
    DatasetError,
    data_digest,
    dataset_arrays,
    simulate_dataset,
    validate_dataset,
)
from problems.quadrotor.problem import MIN_TORQUE, QuadrotorProblem
from problems.quadrotor.scoring.holdout import HoldoutSplit


@pytest.fixture(scope="module")
def df():
    return simulate_dataset("paper", dt=0.05)


def test_angles_beyond_the_bound_are_refused_naming_column_and_row(df):
    bad = df.copy()
    bad[["phi", "theta", "psi"]] *= 1e150
    first = int(np.flatnonzero(np.abs(bad["phi"].to_numpy()) > MAX_ANGLE)[0])
    with pytest.raises(DatasetError, match=rf"column 'phi' has .* at row {first} .*<= 100 rad"):
        validate_dataset(bad, source="x.parquet")
    fine = df.copy()
    fine["psi"] = np.linspace(-MAX_ANGLE, MAX_ANGLE, len(df))  # unwrapped yaw up to the bound
    validate_dataset(fine)


@pytest.mark.parametrize("column", ["tau_phi", "dtheta", "ddpsi"])
def test_non_physical_magnitudes_are_refused(df, column):
    bad = df.copy()
    bad.loc[7, column] = 1e300
    with pytest.raises(DatasetError, match=rf"column '{column}' has 1e\+300 at row 7"):
        validate_dataset(bad, source="x.parquet")


def test_messages_show_plain_numbers(df):
    bad = df.copy()
    bad.loc[3, "t"] = bad.loc[2, "t"]
    with pytest.raises(DatasetError) as info:
        validate_dataset(bad)
    assert "np.float64" not in str(info.value) and "t = 0.1 after t = 0.1" in str(info.value)
    bad = df.copy()
    bad.loc[4, "phi"] = np.nan
    with pytest.raises(DatasetError, match=r"non-finite value \(nan\) at row 4"):
        validate_dataset(bad)
    constant = df.copy()
    constant["phi"] = 0.06
    with pytest.raises(ValueError, match=r"range of phi must be non-empty; got \[0.06, 0.06\]"):
        QuadrotorProblem.from_dataset(constant)
    # constant but for rounding: its model would overflow when normalising an angle
    constant["phi"] = 0.06 + 1e-12 * np.arange(len(df))
    with pytest.raises(ValueError, match=r"range of phi must be non-empty.*narrower than 1e-09"):
        QuadrotorProblem.from_dataset(constant)


def test_torques_too_small_to_identify_are_refused(df):
    tiny = df.copy()
    tiny[[c for c in df.columns if c != "t"]] *= 1e-300
    with pytest.raises(ValueError, match="every torque is below 1e-09 N m"):
        QuadrotorProblem.from_dataset(tiny)
    small = df.copy()
    scale = 2 * MIN_TORQUE / np.abs(df[["tau_phi", "tau_theta", "tau_psi"]].to_numpy()).max()
    small[["tau_phi", "tau_theta", "tau_psi"]] *= scale
    QuadrotorProblem.from_dataset(small)  # above the floor: accepted


def test_the_fingerprint_names_the_data_and_every_option(df):
    base = QuadrotorProblem.from_dataset(df, source="a.parquet").fingerprint()
    assert base == QuadrotorProblem.from_dataset(df, source="b.csv").fingerprint()
    assert base["data_sha256"] == data_digest(*dataset_arrays(df))
    nudged = df.copy()
    nudged.loc[10, "tau_theta"] = np.nextafter(nudged.loc[10, "tau_theta"], np.inf)
    nudged_digest = QuadrotorProblem.from_dataset(nudged).fingerprint()["data_sha256"]
    assert nudged_digest != base["data_sha256"]
    variants = {
        "refine": {"refine": False},
        "max_nfev": {"max_nfev": 1},
        "jacobian": {"jacobian": "golub-pereyra"},
        "memberships": {"memberships": 4},
        "holdout": {"holdout": HoldoutSplit()},
        "regulariser": {"regulariser": "ridge"},
    }
    for option, kwargs in variants.items():
        other = QuadrotorProblem.from_dataset(df, **kwargs).fingerprint()
        changed = {k for k in base if base[k] != other[k]}
        assert option in changed, option
        assert "data_sha256" not in changed
    assert QuadrotorProblem.generalising(df).fingerprint()["method"] == "generalising"
    assert base["method"] == "paper"


def test_a_data_set_in_degrees_is_refused_by_its_pitch_as_a_log_is():
    # the excitation flight reaches about 0.5 rad: 28.6 in degrees, far beyond pi/2
    exc = simulate_dataset("excitation", dt=0.05, duration=6.0)
    validate_dataset(exc, source="rad.parquet")  # radians pass
    bad = exc.copy()
    bad[["phi", "theta", "psi"]] = np.degrees(bad[["phi", "theta", "psi"]])
    first = int(np.flatnonzero(np.abs(bad["theta"].to_numpy()) >= np.pi / 2)[0])
    with pytest.raises(
        DatasetError,
        match=rf"deg.parquet: column 'theta' .* at row {first}, "
        r"beyond pi/2 .* in degrees",
    ):
        validate_dataset(bad, source="deg.parquet")
