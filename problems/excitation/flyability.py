"""Can the rotors fly an attitude trajectory? Squared rotor speeds sample by sample.

Along an attitude-only trajectory the vehicle holds its altitude, so the total thrust is
``U = m g / (cos phi cos theta)`` (the vertical component of the thrust carries the weight; the
same thrust :func:`problems.quadrotor.physics.flightlog.to_log_form` uses). The generalised torques
``tau`` of the rigid body (:func:`problems.quadrotor.physics.model.inverse_dynamics`) become body torques
``tau_B`` (``W(q)^T tau_B = tau``), and the rotor mixer ``M`` (arm length, thrust and drag
factors, layout: :class:`problems.quadrotor.physics.flightlog.Mixer`) gives the squared rotor speeds::

    (w1^2, w2^2, w3^2, w4^2) = M^-1 (U, tau_B).

A sample is flyable when every ``w_i^2 >= 0`` (no rotor has to push downwards) and, with a
speed limit, every ``w_i <= max_rotor_speed``. This is :func:`problems.quadrotor.physics.model.rotor_speeds`
for the "plus" layout, without its warning and for either layout.

The constraint violation of a trajectory (0 when every sample is flyable) is the mean over
samples of the amount by which the squared speeds leave ``[0, max_rotor_speed^2]``, in units of
the hover value ``m g / (4 k)``: continuous, so that the search is led towards flyable designs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from problems.quadrotor.physics import Mixer, QuadrotorParams, body_torques, inverse_dynamics

__all__ = ["Flyability", "altitude_hold_thrust", "squared_rotor_speeds", "flyability"]


def altitude_hold_thrust(q: np.ndarray, params: QuadrotorParams) -> np.ndarray:
    """``U = m g / (cos phi cos theta)`` [N], shape ``(N,)``, for attitudes ``q`` ``(N, 3)``."""
    q = np.asarray(q, dtype=np.float64)
    return params.mass * params.gravity / (np.cos(q[:, 0]) * np.cos(q[:, 1]))


def squared_rotor_speeds(
    q: np.ndarray, tau: np.ndarray, params: QuadrotorParams, mixer: Mixer
) -> np.ndarray:
    """``w_i^2`` [rad^2/s^2], ``(N, 4)``, that fly attitudes ``q`` with generalised torques ``tau``."""
    demand = np.column_stack([altitude_hold_thrust(q, params), body_torques(q, tau)])
    return np.linalg.solve(mixer.matrix(), demand.T).T


@dataclass(frozen=True)
class Flyability:
    """The rotors' verdict on a trajectory.

    Attributes:
        squared_speeds: ``(N, 4)`` w_i^2 [rad^2/s^2].
        feasible: ``(N,)`` True where the sample is flyable.
        violation: the constraint violation (module docstring), 0 when every sample is flyable.
    """

    squared_speeds: np.ndarray
    feasible: np.ndarray
    violation: float

    @property
    def fraction(self) -> float:
        """The fraction of flyable samples."""
        return float(np.mean(self.feasible))


def flyability(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    params: QuadrotorParams | None = None,
    mixer: Mixer | None = None,
    max_rotor_speed: float | None = None,
) -> Flyability:
    """Whether the rotors can fly ``(q, dq, ddq)`` (each ``(N, 3)``), sample by sample.

    Args:
        q, dq, ddq: the attitude trajectory.
        params: mass, gravity, inertias (default: the paper's).
        mixer: the rotor geometry and factors (default: :class:`Mixer` defaults). Its thrust
            and drag factors are the ones used, not ``params``'.
        max_rotor_speed: w_max [rad/s], or None for no upper limit.
    """
    params = params or QuadrotorParams()
    mixer = mixer or Mixer()
    if max_rotor_speed is not None and not (np.isfinite(max_rotor_speed) and max_rotor_speed > 0):
        raise ValueError(
            f"max_rotor_speed must be a positive number [rad/s]; got {max_rotor_speed!r}"
        )
    tau = inverse_dynamics(q, dq, ddq, params)
    squared = squared_rotor_speeds(q, tau, params, mixer)
    hover = params.mass * params.gravity / (4.0 * mixer.thrust_factor)
    excess = np.maximum(0.0, -squared)
    if max_rotor_speed is not None:
        excess = excess + np.maximum(0.0, squared - float(max_rotor_speed) ** 2)
    worst = excess.max(axis=1)
    return Flyability(squared, worst == 0.0, float(np.mean(worst) / hover))
