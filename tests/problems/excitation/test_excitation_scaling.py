"""The largest flyable amplitude factor and the shortest flyable duration, against hand limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from problems.excitation.assessment import Vehicle
from problems.excitation.design import SineExcitation
from problems.excitation.flyability import flyability
from problems.excitation.scaling import flyable_scale, scaled, shortest_flyable_duration
from problems.quadrotor.physics import Mixer, QuadrotorParams, make_trajectory, sample_times

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
VEHICLE = Vehicle(PARAMS, Mixer(arm_length=0.25))


def _roll(amplitude: float, frequency: float = 1.0) -> SineExcitation:
    """phi = A sin(2 pi f t) alone, 4 s at dt = 0.05 s: the samples include its peak
    (t = 1 / (4 f) for f = 1 or 0.125 Hz)."""
    amplitudes = np.zeros((3, 1))
    amplitudes[0, 0] = amplitude
    return SineExcitation(amplitudes, np.full((3, 1), frequency), np.zeros((3, 1)), 4.0, 0.05)


def test_scaled_multiplies_the_amplitudes_only():
    e = SineExcitation(np.full((3, 2), 0.1), np.full((3, 2), 0.3), np.full((3, 2), 1.0), 4.0, 0.1)
    s = scaled(e, 2.5)
    np.testing.assert_allclose(s.amplitudes, 0.25)
    np.testing.assert_array_equal(s.frequencies, e.frequencies)
    np.testing.assert_array_equal(s.phases, e.phases)
    assert (s.duration, s.dt) == (4.0, 0.1)
    with pytest.raises(ValueError, match="factor must be a non-negative finite number"):
        scaled(e, -1.0)


def test_scaling_keeps_the_yaw_ramp_unscaled():
    e = SineExcitation(np.full((3, 1), 0.1), np.full((3, 1), 0.5), np.zeros((3, 1)), 4.0, 0.1, 1.5)
    assert scaled(e, 0.5).yaw_rate == 1.5
    # the factor is the largest on the grid whose scaled-sines-plus-ramp flight is flown, found
    # here by building every candidate flight anew
    factor = flyable_scale(_ramped_roll(1.0), VEHICLE, step=0.05, max_scale=3.0)

    def flown(s):
        q, dq, ddq = scaled(_ramped_roll(1.0), s).motion()
        return flyability(q, dq, ddq, PARAMS, VEHICLE.mixer).feasible.all()

    assert 0 < factor < 3.0 and flown(factor) and not flown(factor + 0.05)


def _ramped_roll(amplitude: float) -> SineExcitation:
    """phi and theta at 1 Hz with a 3 rad/s yaw ramp: the turn couples them (Coriolis)."""
    amplitudes = np.array([[amplitude * 0.2], [amplitude * 0.2], [0.0]])
    return SineExcitation(
        amplitudes, np.full((3, 1), 1.0), np.array([[0.0], [1.0], [0.0]]), 4.0, 0.05, 3.0
    )


def test_roll_factor_ends_where_a_rotor_would_push_down():
    # By hand (plus layout, pure roll: body torque Ix ddphi, thrust U = m g / cos phi): rotor 4
    # stops once Ix |ddphi| = l U / 2. At the peak phi = s A, ddphi = -s A w^2, so the limit s*
    # solves Ix s A w^2 cos(s A) = m g l / 2 (the peak is the worst sample while s A < 0.86).
    amplitude, w = 0.2, 2 * math.pi * 1.0
    m_g_l = PARAMS.mass * PARAMS.gravity * 0.25
    limit = scipy.optimize.brentq(
        lambda s: PARAMS.Ix * s * amplitude * w**2 * math.cos(s * amplitude) - m_g_l / 2, 0.1, 4.0
    )
    assert 0.2 < limit * amplitude < 0.86
    factor = flyable_scale(_roll(amplitude), VEHICLE, step=0.01)
    assert factor == pytest.approx(math.floor(limit / 0.01) * 0.01, abs=1e-9)
    q, dq, ddq = scaled(_roll(amplitude), factor + 0.01).motion()
    assert not flyability(q, dq, ddq, PARAMS, VEHICLE.mixer).feasible.all()


def test_the_angle_limit_caps_a_slow_flight():
    slow = _roll(0.07, frequency=0.125)  # accelerations far inside the rotors' authority
    assert flyable_scale(slow, VEHICLE, max_angle=0.3) == pytest.approx(4.28, abs=1e-9)
    assert flyable_scale(slow, VEHICLE, max_angle=0.3, step=0.5) == pytest.approx(4.0, abs=1e-9)
    assert flyable_scale(slow, VEHICLE, max_scale=2.0) == pytest.approx(2.0, abs=1e-9)


def test_a_rotor_speed_limit_below_hover_flies_nothing():
    hover = math.sqrt(PARAMS.mass * PARAMS.gravity / (4 * Mixer().thrust_factor))
    limited = Vehicle(PARAMS, Mixer(), max_rotor_speed=0.5 * hover)
    assert flyable_scale(_roll(0.2), limited) == 0.0


def test_shortest_flyable_duration_is_the_first_flyable_on_the_grid():
    duration = shortest_flyable_duration("paper", VEHICLE, dt=0.02, start=4.0, step=2.0)

    def flown(T):
        q, dq, ddq = make_trajectory("paper", T).angles(sample_times(T, 0.02))
        return flyability(q, dq, ddq, PARAMS, VEHICLE.mixer).feasible.all()

    assert duration > 4.0 and (duration - 4.0) % 2.0 == 0
    assert flown(duration) and not flown(duration - 2.0)
    with pytest.raises(ValueError, match="not flyable over any duration from 4 s to 5 s"):
        shortest_flyable_duration("paper", VEHICLE, dt=0.02, start=4.0, max_duration=5.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"step": 0.0}, "step must be a positive"), ({"max_angle": -1}, "max_angle must be")],
)
def test_bad_numbers_name_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message):
        flyable_scale(_roll(0.1), VEHICLE, **kwargs)
