"""Flyable baselines for a designed excitation: common flights at their largest flyable size.

Issue 27: a design is compared only with flights the vehicle can fly. Each baseline is a
common shape scaled by the largest amplitude factor on a 0.01 grid at which every sample is
flown and |phi|, |theta| stay within the angle limit (:mod:`problems.excitation.scaling`),
over the design's duration and samples:

* ``paper manoeuvre``: the paper's flat-output flight (Nemes 2016: x = y = z = r(t),
  psi = 2 pi r(t), the crackle profile) over the duration, its angles, rates and accelerations
  scaled by the factor (the same attitude path, smaller);
* ``default sines``: the default sum of sines of ``experiments.simulate --trajectory
  excitation``, amplitudes scaled;
* ``random multisine``: a random-phase multisine of the same band (0.1-1 Hz): the ten
  frequencies 0.1, 0.2, ..., 1.0 Hz (whole periods over 10 s) dealt to phi, theta, psi in turn
  (phi 0.1, 0.4, 0.7, 1.0; theta 0.2, 0.5, 0.8; psi 0.3, 0.6, 0.9 Hz: no two angles share a
  frequency), equal amplitudes, phases uniform from ``default_rng(MULTISINE_SEED)``, amplitudes
  scaled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.scaling import flyable_motion_scale, flyable_scale, scaled
from problems.quadrotor.physics import ExcitationTrajectory, make_trajectory

__all__ = ["BASELINES", "MULTISINE_SEED", "Baseline", "flyable_baselines", "random_multisine"]

#: The baselines, in table order.
BASELINES = ("paper manoeuvre", "default sines", "random multisine")
#: The seed of the random multisine's phases.
MULTISINE_SEED = 27
#: The random multisine's frequencies per angle [Hz] (module docstring).
MULTISINE_FREQUENCIES = ((0.1, 0.4, 0.7, 1.0), (0.2, 0.5, 0.8), (0.3, 0.6, 0.9))


class Baseline(NamedTuple):
    """A flyable baseline: its sampled motion, each ``(N, 3)``, and the factor applied."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    factor: float


def random_multisine(limits: ExcitationLimits) -> SineExcitation:
    """The unscaled random-phase multisine (module docstring), amplitude 0.1 rad per term; the
    angle with fewer terms gets a zero-amplitude term to fill the ``(3, 4)`` arrays."""
    k = max(len(f) for f in MULTISINE_FREQUENCIES)
    rng = np.random.default_rng(MULTISINE_SEED)
    amplitudes, frequencies = np.zeros((3, k)), np.ones((3, k))
    for i, f in enumerate(MULTISINE_FREQUENCIES):
        amplitudes[i, : len(f)] = 0.1
        frequencies[i, : len(f)] = f
    phases = rng.uniform(0.0, 2.0 * math.pi, size=(3, k))
    return SineExcitation(amplitudes, frequencies, phases, limits.duration, limits.dt)


def _sines_baseline(shape: SineExcitation, vehicle: Vehicle, limits: ExcitationLimits):
    factor = flyable_scale(shape, vehicle, max_angle=limits.max_angle)
    flight = scaled(shape, factor)
    return Baseline(flight.times(), *flight.motion(), factor)


def flyable_baselines(limits: ExcitationLimits, vehicle: Vehicle) -> dict[str, Baseline]:
    """``{name: Baseline}`` of :data:`BASELINES` for ``limits``' duration and samples."""
    t = limits.times()
    q, dq, ddq = make_trajectory("paper", limits.duration).angles(t, vehicle.params.gravity)
    factor = flyable_motion_scale(q, dq, ddq, vehicle, limits.max_angle)
    default = ExcitationTrajectory(duration=limits.duration)
    default_shape = SineExcitation(
        np.array(default.amplitudes),
        np.array(default.frequencies),
        np.array(default.phases),
        limits.duration,
        limits.dt,
    )
    return {
        "paper manoeuvre": Baseline(t, factor * q, factor * dq, factor * ddq, factor),
        "default sines": _sines_baseline(default_shape, vehicle, limits),
        "random multisine": _sines_baseline(random_multisine(limits), vehicle, limits),
    }
