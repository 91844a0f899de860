"""The largest flyable version of a trajectory shape: amplitudes scaled, or the flight slowed.

A trajectory the rotors cannot fly (:mod:`problems.excitation.flyability`) can be made
flyable without choosing a new shape: a sum of sines by scaling all its amplitudes by one
factor (the accelerations shrink with it), a flat-output flight by flying it over a longer
duration. Both rules pick the most aggressive flyable version on a fixed grid, so the result
depends on the shape and the vehicle only:

* :func:`flyable_scale`: the largest multiple ``s`` of ``step`` such that the excitation with
  amplitudes ``s A`` and its yaw ramp unchanged (and every smaller multiple) is flown at every
  sample and keeps |phi| and |theta| within ``max_angle``;
* :func:`flyable_motion_scale`: the same for any sampled motion ``(q, dq, ddq)``, all three
  multiplied by ``s`` (the attitude path flown with its angles scaled, on the same clock), with
  optional rate limits;
* :func:`shortest_flyable_duration`: the shortest duration on a grid ``start, start + step,
  ...`` over which a registered trajectory is flown at every sample.

Used by ``benchmarks.bench_excitation`` to build held-out flights a vehicle can fly, and the
flyable version of the default sum of sines.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from evo.messages import shown
from problems.excitation.assessment import Vehicle
from problems.excitation.design import SineExcitation
from problems.excitation.flyability import flyability
from problems.quadrotor.physics import make_trajectory, positive_number, sample_times

__all__ = ["scaled", "flyable_scale", "flyable_motion_scale", "shortest_flyable_duration"]


def scaled(excitation: SineExcitation, factor: float) -> SineExcitation:
    """``excitation`` with every amplitude multiplied by ``factor`` (>= 0); its yaw ramp kept."""
    if not (math.isfinite(factor) and factor >= 0):
        raise ValueError(f"factor must be a non-negative finite number; got {shown(factor)}")
    return dataclasses.replace(excitation, amplitudes=excitation.amplitudes * factor)


def _flown(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, vehicle: Vehicle, max_angle) -> bool:
    if max_angle is not None and np.abs(q[:, :2]).max() > max_angle:
        return False
    rotors = flyability(q, dq, ddq, vehicle.params, vehicle.mixer, vehicle.max_rotor_speed)
    return bool(rotors.feasible.all())


def flyable_scale(
    excitation: SineExcitation,
    vehicle: Vehicle,
    max_angle: float | None = None,
    step: float = 0.01,
    max_scale: float = 100.0,
) -> float:
    """The largest amplitude factor on the grid ``step, 2 step, ...`` that ``vehicle`` flies.

    Scans upwards and stops at the first factor that is not flown at every sample (or takes
    |phi| or |theta| beyond ``max_angle``), so every factor up to the result is flyable.

    Args:
        excitation: the shape; its duration and dt are the samples checked.
        vehicle: rigid body, rotors and optional speed limit.
        max_angle: limit on |phi| and |theta| [rad], or None for none.
        step: the grid spacing of the factor.
        max_scale: the largest factor tried.

    Returns:
        The factor, 0 when even ``step`` is not flyable, ``max_scale`` rounded down to the grid
        when every factor tried is.
    """
    # the sines' motion is linear in the amplitudes: scale it, not the sines; the ramp stays
    q, dq, ddq = dataclasses.replace(excitation, yaw_rate=0.0).motion()
    ramp, ramp_rate = np.zeros_like(q), np.zeros(3)
    ramp[:, 2], ramp_rate[2] = excitation.yaw_ramp(), excitation.yaw_rate
    return flyable_motion_scale(
        q, dq, ddq, vehicle, max_angle, step=step, max_scale=max_scale, offset=(ramp, ramp_rate)
    )


def flyable_motion_scale(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    vehicle: Vehicle,
    max_angle: float | None = None,
    max_rates: np.ndarray | None = None,
    step: float = 0.01,
    max_scale: float = 100.0,
    offset: tuple[np.ndarray, np.ndarray] | None = None,
) -> float:
    """The largest factor ``s`` on the grid ``step, 2 step, ...`` such that ``vehicle`` flies
    ``(s q, s dq, s ddq)`` (each ``(N, 3)``) at every sample, within the limits.

    Scans upwards and stops at the first factor that fails, so every factor up to the result
    passes.

    Args:
        q, dq, ddq: the motion's shape.
        vehicle: rigid body, rotors and optional speed limit.
        max_angle: limit on |phi| and |theta| [rad], or None for none.
        max_rates: ``(3,)`` limits on |dphi|, |dtheta|, |dpsi| [rad/s], or None for none.
        step, max_scale: the grid spacing and the largest factor tried.
        offset: ``(q0 (N, 3), dq0 (3,))`` an unscaled part added after scaling (a constant-rate
            yaw ramp: its angle and rate), or None.

    Returns:
        The factor, 0 when even ``step`` fails, ``max_scale`` rounded down to the grid when
        every factor tried passes.
    """
    step = positive_number("step", step)
    max_scale = positive_number("max_scale", max_scale)
    if max_angle is not None:
        max_angle = positive_number("max_angle", max_angle)
    q, dq, ddq = (np.asarray(a, dtype=np.float64) for a in (q, dq, ddq))
    q0, dq0 = (np.zeros_like(q), np.zeros(3)) if offset is None else offset
    limits = None if max_rates is None else np.asarray(max_rates, dtype=np.float64)
    best = 0.0
    for n in range(1, int(math.floor(max_scale / step + 1e-9)) + 1):
        factor = n * step
        rates = factor * dq + dq0
        if limits is not None and np.any(np.abs(rates).max(axis=0) > limits):
            break
        if not _flown(factor * q + q0, rates, factor * ddq, vehicle, max_angle):
            break
        best = factor
    return best


def shortest_flyable_duration(
    trajectory: str,
    vehicle: Vehicle,
    dt: float,
    start: float,
    step: float = 1.0,
    max_duration: float = 100.0,
    **options: object,
) -> float:
    """The shortest duration ``start + n step`` (n = 0, 1, ...) over which ``vehicle`` flies
    the registered ``trajectory`` (:func:`~problems.quadrotor.physics.trajectory.make_trajectory`) at
    every sample ``0, dt, ..., T``.

    Raises:
        ValueError: bad numbers, or no duration up to ``max_duration`` is flyable.
    """
    dt, start, step = (
        positive_number("dt", dt),
        positive_number("start", start),
        positive_number("step", step),
    )
    max_duration = positive_number("max_duration", max_duration)
    for n in range(int(math.floor((max_duration - start) / step + 1e-9)) + 1):
        duration = start + n * step
        times = sample_times(duration, dt)
        q, dq, ddq = make_trajectory(trajectory, duration, **options).angles(
            times, vehicle.params.gravity
        )
        if _flown(q, dq, ddq, vehicle, None):
            return duration
    raise ValueError(
        f"the {trajectory!r} trajectory is not flyable over any duration from {start:g} s to "
        f"{max_duration:g} s in steps of {step:g} s"
    )
