"""The test-flight distribution: seeded, flyable, within the envelope, both kinds, spread out."""

from __future__ import annotations

import numpy as np
import pytest

from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits
from problems.excitation.flight_distribution import (
    DESIGN_SEED,
    SCALE_STEP,
    TEST_SEED,
    draw_flights,
    motion_dataset,
    within_envelope,
)
from problems.excitation.flyability import flyability
from problems.quadrotor.physics import QuadrotorParams, dataset_arrays, inverse_dynamics

VEHICLE = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
LIMITS = ExcitationLimits()


@pytest.fixture(scope="module")
def flights():
    return draw_flights(6, TEST_SEED)


def test_every_flight_is_flown_everywhere_within_the_envelope(flights):
    for f in flights:
        rotors = flyability(f.q, f.dq, f.ddq, VEHICLE.params, VEHICLE.mixer)
        assert rotors.feasible.all(), f.name
        assert np.abs(f.q[:, :2]).max() <= LIMITS.max_angle + 1e-12, f.name
        assert (np.abs(f.dq).max(axis=0) <= LIMITS.rate_limits + 1e-12).all(), f.name


def test_kinds_alternate_and_a_draw_is_a_prefix_of_a_longer_one(flights):
    assert [f.kind for f in flights] == ["multisine", "manoeuvre"] * 3
    again = draw_flights(3, TEST_SEED)
    for a, b in zip(again, flights[:3], strict=True):
        assert a.name == b.name
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.ddq, b.ddq)


def test_another_seed_draws_other_flights(flights):
    other = draw_flights(2, DESIGN_SEED)
    assert not np.allclose(other[0].q, flights[0].q)
    assert not np.allclose(other[1].q[-1], flights[1].q[-1])


def test_a_multisine_is_its_fraction_of_the_largest_flyable_version(flights):
    f = flights[0]
    u = f.description["fraction_of_largest"]
    assert 0.4 <= u <= 1.0
    largest = [a / u for a in (f.q, f.dq, f.ddq)]
    assert within_envelope(*largest, VEHICLE, LIMITS)
    # one grid step more fails: the largest passing factor of the shape was taken
    top = f.description["largest_factor"]
    bigger = [a * (top + SCALE_STEP) / top for a in largest]
    assert not within_envelope(*bigger, VEHICLE, LIMITS)


def test_the_manoeuvres_are_flat_output_flights_of_the_stated_path(flights):
    f = flights[1]
    d = f.description
    assert d["profile"] in ("paper", "rest-to-rest")
    assert 3.0 <= d["duration"] <= 10.0 and 0.5 <= np.hypot(*d["displacement"][:2]) <= 8.0
    assert d["displacement"][2] == 0.0
    # the heading ends at the drawn change (the profile goes from 0 to 1)
    assert f.q[-1, 2] - f.q[0, 2] == pytest.approx(d["yaw_displacement"], abs=1e-6)


def test_the_flights_spread_over_the_envelope(flights):
    peaks = np.array([np.abs(f.q[:, :2]).max() for f in flights])
    assert peaks.max() > 0.4 and peaks.min() < 0.1


def test_motion_dataset_holds_the_exact_torques(flights):
    f = flights[1]
    t, q, dq, ddq, tau = dataset_arrays(f.dataset(VEHICLE))
    np.testing.assert_array_equal(q, f.q)
    np.testing.assert_allclose(tau, inverse_dynamics(f.q, f.dq, f.ddq, VEHICLE.params))
    assert motion_dataset(t, q, dq, ddq, VEHICLE).attrs["flight"] == {}


@pytest.mark.parametrize(("n", "seed"), [(0, 1), (2, -1), (True, 1)])
def test_bad_arguments_are_named(n, seed):
    with pytest.raises(ValueError, match="must be"):
        draw_flights(n, seed)
