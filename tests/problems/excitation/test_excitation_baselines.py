"""The flyable baselines: each the largest flyable version of its shape, against brute checks."""

from __future__ import annotations

import numpy as np
import pytest

from problems.excitation.assessment import Vehicle
from problems.excitation.baselines import (
    BASELINES,
    MULTISINE_FREQUENCIES,
    flyable_baselines,
    random_multisine,
)
from problems.excitation.design import ExcitationLimits
from problems.excitation.flyability import flyability
from problems.quadrotor.physics import QuadrotorParams, make_trajectory

VEHICLE = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
LIMITS = ExcitationLimits(duration=4.0, dt=0.05)


@pytest.fixture(scope="module")
def baselines():
    return flyable_baselines(LIMITS, VEHICLE)


def _flown(q, dq, ddq) -> bool:
    rotors = flyability(q, dq, ddq, VEHICLE.params, VEHICLE.mixer)
    return bool(rotors.feasible.all()) and np.abs(q[:, :2]).max() <= LIMITS.max_angle


def test_each_baseline_is_flown_and_one_grid_step_more_is_not(baselines):
    assert tuple(baselines) == BASELINES
    for name, b in baselines.items():
        assert 0 < b.factor < 100, name
        assert _flown(b.q, b.dq, b.ddq), name
        grow = (b.factor + 0.01) / b.factor  # every part of the motion is linear in the factor
        assert not _flown(b.q * grow, b.dq * grow, b.ddq * grow), name
        assert b.t.shape == (b.q.shape[0],) == (81,)


def test_the_paper_manoeuvre_is_the_paper_flight_scaled(baselines):
    b = baselines["paper manoeuvre"]
    q, dq, ddq = make_trajectory("paper", LIMITS.duration).angles(b.t, VEHICLE.params.gravity)
    np.testing.assert_allclose(b.q, b.factor * q)
    np.testing.assert_allclose(b.ddq, b.factor * ddq)


def test_the_random_multisine_deals_the_band_to_the_angles():
    e = random_multisine(ExcitationLimits())
    used = [set(e.frequencies[i][e.amplitudes[i] > 0].round(9)) for i in range(3)]
    assert [sorted(u) for u in used] == [sorted(f) for f in MULTISINE_FREQUENCIES]
    assert not (used[0] & used[1] or used[0] & used[2] or used[1] & used[2])
    assert sorted(set().union(*used)) == pytest.approx(np.arange(1, 11) / 10)
    again = random_multisine(ExcitationLimits())
    np.testing.assert_array_equal(e.phases, again.phases)  # seeded
