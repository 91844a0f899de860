"""One trajectory judged as an excitation: information, limits and flyability in one record.

Used by the design problem for every candidate and by the command and the benchmark for any
trajectory (a design, the default sum of sines, the paper's flight). The constraint violation
is the sum of three normalised parts, each 0 when its limit holds:

* angles: ``sum_i max(0, max_t |q_i| / limit_i - 1)`` over phi, theta (``max_angle``) and psi
  without its constant-rate ramp, if any (``max_yaw``: a heading is no constraint of the
  vehicle, and psi is no input of D(q));
* rates: ``sum_i max(0, max_t |dq_i| / rate_limit_i - 1)`` (``max_rate`` for phi and theta,
  ``max_yaw_rate`` for psi, ramp included);
* rotors: :func:`problems.excitation.flyability.flyability`'s violation.

The reference partitions are laid over the admissible angle box of the limits
(``normalisation="box"``: phi and theta in ``[-max_angle, max_angle]``, psi in
``[-max_yaw, max_yaw]``), so a design is judged on the whole region a later flight may visit: a
trajectory that covers only a corner of it leaves rules without data (rank deficiency). Over
the trajectory's own range (``"data"``, what the identification uses) a trajectory with a tiny
theta range would look excellent to the D-criterion, its derivative columns scaled by
``1 / range``, and tell nothing about the rest of the box.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from problems.excitation.design import ExcitationLimits
from problems.excitation.flyability import flyability
from problems.excitation.information import (
    REFERENCE_LAMBDA,
    REFERENCE_MEMBERSHIPS,
    Information,
    ReferenceClass,
    information,
)
from problems.quadrotor.physics import Mixer, QuadrotorParams

__all__ = ["NORMALISATIONS", "ExcitationAssessment", "Vehicle", "assess_motion"]

#: Where the reference partitions are laid (module docstring).
NORMALISATIONS = ("box", "data")


@dataclass(frozen=True)
class Vehicle:
    """What flies the excitation: the rigid body, its rotors and an optional speed limit."""

    params: QuadrotorParams = QuadrotorParams()
    mixer: Mixer = Mixer()
    max_rotor_speed: float | None = None

    def to_dict(self) -> dict:
        return {
            "params": asdict(self.params),
            "mixer": self.mixer.to_dict(),
            "max_rotor_speed": self.max_rotor_speed,
        }


@dataclass(frozen=True)
class ExcitationAssessment:
    """A trajectory's information criteria, extremes and constraint violations.

    Attributes:
        information: the criteria at the reference partitions.
        max_angles: ``(3,)`` max |phi|, |theta|, |psi - yaw ramp| [rad].
        max_rates: ``(3,)`` max |dphi|, |dtheta|, |dpsi| [rad/s] (ramp included).
        angle_violation, rate_violation, rotor_violation: the parts of the violation.
        flyable_fraction: the fraction of samples the rotors can fly.
    """

    information: Information
    max_angles: np.ndarray
    max_rates: np.ndarray
    angle_violation: float
    rate_violation: float
    rotor_violation: float
    flyable_fraction: float

    @property
    def violation(self) -> float:
        """The total constraint violation (0 = within every limit and flyable everywhere)."""
        return self.angle_violation + self.rate_violation + self.rotor_violation

    def to_dict(self) -> dict:
        return {
            **self.information.to_dict(),
            "max_angles": [float(v) for v in self.max_angles],
            "max_rates": [float(v) for v in self.max_rates],
            "angle_violation": self.angle_violation,
            "rate_violation": self.rate_violation,
            "rotor_violation": self.rotor_violation,
            "flyable_fraction": self.flyable_fraction,
            "violation": self.violation,
        }


def assess_motion(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    limits: ExcitationLimits,
    vehicle: Vehicle,
    penalty: np.ndarray | None = None,
    lam: float = REFERENCE_LAMBDA,
    memberships: int = REFERENCE_MEMBERSHIPS,
    normalisation: str = "box",
    yaw_ramp: np.ndarray | None = None,
    reference: ReferenceClass | None = None,
) -> ExcitationAssessment:
    """Judge the trajectory ``(q, dq, ddq)`` (each ``(N, 3)``) against ``limits``.

    Args:
        yaw_ramp: ``(N,)`` the constant-rate part of psi (``yaw_rate * t``), not bound by
            ``max_yaw``; None: none. Flyability and the criteria see the whole trajectory.
        penalty: the smoothness penalty ``L`` (computed when None; pass it to save the work).
        lam: the penalty strength of the D-criterion.
        memberships: of the reference partitions.
        normalisation: one of :data:`NORMALISATIONS` (module docstring).
        reference: the model class of the criteria (``penalty`` must be its penalty); None:
            the paper's structure with ``memberships`` Zadeh memberships.

    Raises:
        ValueError: phi or theta is constant (no reference partition can be built on it) with
            ``normalisation="data"``, or an unknown normalisation.
    """
    if normalisation not in NORMALISATIONS:
        raise ValueError(
            f"normalisation must be one of {', '.join(NORMALISATIONS)}; got {normalisation!r}"
        )
    q, dq = np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64)
    max_angles = np.abs(q).max(axis=0)
    if yaw_ramp is not None:
        ramp = np.asarray(yaw_ramp, dtype=np.float64)
        if ramp.shape != q.shape[:1]:
            raise ValueError(
                f"yaw_ramp must have shape ({q.shape[0]},), one value per sample; got {ramp.shape}"
            )
        max_angles[2] = np.abs(q[:, 2] - ramp).max()
    max_rates = np.abs(dq).max(axis=0)
    angle_violation = float(np.sum(np.maximum(0.0, max_angles / limits.angle_limits - 1.0)))
    rate_violation = float(np.sum(np.maximum(0.0, max_rates / limits.rate_limits - 1.0)))
    rotors = flyability(q, dq, ddq, vehicle.params, vehicle.mixer, vehicle.max_rotor_speed)
    if reference is None:
        reference = ReferenceClass("zadeh", memberships)
    if penalty is None:
        penalty = reference.penalty()
    ranges = None
    if normalisation == "box":
        ranges = np.column_stack([-limits.angle_limits, limits.angle_limits])
    A = reference.matrix(q, dq, ddq, ranges)
    info = information(A, penalty, lam)
    return ExcitationAssessment(
        info,
        max_angles,
        max_rates,
        angle_violation,
        rate_violation,
        rotors.violation,
        rotors.fraction,
    )
