"""Plausibility checks of a flight log before its derivatives are estimated (issue 26).

A log that parses can still be wrong in ways that give a fit and no warning: angles in degrees
(inertias 57 times too small), ``t`` in milliseconds, a yaw wrapped to (-pi, pi] as autopilots
store it (a 2 pi jump the derivative estimation turns into a huge acceleration), a dropout
bridged as if the samples were adjacent, a negative rotor speed (speeds enter squared, so its
sign is lost). Each check here refuses such a log with a :class:`~problems.quadrotor.physics.data.DatasetError`
naming the column, the row and the likely cause, or (the yaw) repairs it:

- :func:`check_log_size`: at most :data:`MAX_LOG_ROWS` rows (every sample is held in memory by
  the derivative estimation, and choosing it takes minutes per 100,000 rows);
- :func:`check_sampling`: a median sampling interval of at most :data:`MAX_SAMPLING_INTERVAL`
  (``t`` in seconds) and no gap longer than :data:`GAP_FACTOR` times it;
- :func:`checked_euler_angles`: ``|theta| < pi/2`` (Z-Y-X angles are singular there),
  ``|phi| <= pi``, no roll jump beyond pi between samples; yaw unwrapped (``numpy.unwrap``);
- :func:`check_rotor_speeds`: no negative rotor speed.
"""

from __future__ import annotations

import math

import numpy as np

from problems.quadrotor.physics.data import DatasetError, check_pitch

__all__ = [
    "GAP_FACTOR",
    "MAX_LOG_ROWS",
    "MAX_SAMPLING_INTERVAL",
    "check_log_size",
    "check_rotor_speeds",
    "check_sampling",
    "checked_euler_angles",
]

#: Most rows a flight log may have (about 17 minutes at 200 Hz).
MAX_LOG_ROWS = 200_000
#: Largest median sampling interval [s] accepted (10 Hz): the dynamics need denser samples, and a
#: larger one usually means ``t`` is not in seconds.
MAX_SAMPLING_INTERVAL = 0.1
#: A step of ``t`` longer than this many median steps is a gap (a dropout).
GAP_FACTOR = 10.0

_DEGREES = "; are the angles in degrees? a flight log holds radians"


def check_log_size(n_rows: int, source: str = "log") -> None:
    """Refuse a log of more than :data:`MAX_LOG_ROWS` rows."""
    if n_rows > MAX_LOG_ROWS:
        raise DatasetError(
            f"{source}: has {n_rows} rows; a flight log may have at most {MAX_LOG_ROWS} (every "
            "sample is held in memory while derivatives are estimated, and choosing the "
            "estimation takes minutes per 100,000 rows): cut it into shorter flights, or keep "
            f"every {math.ceil(n_rows / MAX_LOG_ROWS)}-th row"
        )


def check_sampling(t: np.ndarray, source: str = "log") -> None:
    """Refuse sample times ``(N,)`` (strictly increasing) not in seconds or with a gap."""
    steps = np.diff(t)
    median = float(np.median(steps))
    if median > MAX_SAMPLING_INTERVAL:
        raise DatasetError(
            f"{source}: column 't' steps by {median:.6g} (its median step); t is in seconds, "
            f"and a log for identification needs samples at least every "
            f"{MAX_SAMPLING_INTERVAL:g} s: is t in milliseconds (divide it by 1000)?"
        )
    gaps = np.flatnonzero(steps > GAP_FACTOR * median)
    if gaps.size:
        row = int(gaps[0])
        raise DatasetError(
            f"{source}: a gap of {steps[row]:.6g} s in column 't' after row {row} "
            f"(t = {t[row]:.6g}), {steps[row] / median:.0f} times the median step of "
            f"{median:.6g} s"
            + (f", and {gaps.size - 1} more" if gaps.size > 1 else "")
            + ": derivatives across it would be invented; cut the log at the gap"
        )


def checked_euler_angles(q: np.ndarray, source: str = "log") -> np.ndarray:
    """Z-Y-X Euler angles ``(N, 3)`` checked (module docstring), with psi unwrapped.

    Returns:
        A copy of ``q`` whose psi column is unwrapped (steps of more than pi removed).
    """
    q = np.array(q, dtype=np.float64)
    phi, theta = q[:, 0], q[:, 1]
    check_pitch(theta, source)
    bad = np.flatnonzero(np.abs(phi) > math.pi)
    if bad.size:
        raise DatasetError(
            f"{source}: column 'phi' is {float(phi[bad[0]]):.6g} at row {bad[0]}, "
            f"beyond pi{_DEGREES}"
        )
    jumps = np.flatnonzero(np.abs(np.diff(phi)) > math.pi)
    if jumps.size:
        raise DatasetError(
            f"{source}: column 'phi' jumps from {float(phi[jumps[0]]):.6g} to "
            f"{float(phi[jumps[0] + 1]):.6g} at row {jumps[0] + 1}: a roll through +-pi "
            "(flying upside down) is outside the model"
        )
    q[:, 2] = np.unwrap(q[:, 2])
    return q


def check_rotor_speeds(speeds: np.ndarray, columns: tuple[str, ...], source: str = "log") -> None:
    """Refuse a negative rotor speed in ``speeds`` ``(N, 4)`` [rad/s] (they enter squared)."""
    rows, cols = np.nonzero(speeds < 0)
    if rows.size:
        first = int(np.argmin(rows))
        raise DatasetError(
            f"{source}: column {columns[cols[first]]!r} is "
            f"{float(speeds[rows[first], cols[first]]):.6g} rad/s at row {rows[first]}; rotor "
            "speeds are magnitudes (>= 0): the torques square them, so a sign would be lost"
        )
