"""A design criterion for the model's bias: a fit on a candidate, on representative flights.

The D-criterion and the condition number (:mod:`problems.excitation.information`) measure the
*variance* of the consequents. At realistic noise the identified models' test error is bias
instead: the five-membership structure's approximation error, weighted by where the training
flight puts its samples (``docs/excitation.md``). This criterion measures it directly, on
flights the vehicle is meant to fly (the *representative* flights, given by the user; never
the flights a model is later tested on):

1. the candidate's exact torques for the nominal vehicle (noise free);
2. the reference fit: uniform partitions (5 memberships, the paper's structure), inputs
   normalised to the candidate's own angle range as the identification does, consequents by
   the identification's smoothness-regularised least squares at the reference strength
   (``REFERENCE_LAMBDA``, the D-criterion's);
3. that model's torques on the representative flights (angles outside the candidate's range
   are clamped to it, as a model identified on it would do), against their exact torques.

``log10_prediction_error`` is ``log10`` of the relative RMS error over the representative
flights joined (``||tau_model - tau||_F / ||tau||_F``), minimised.

With ``noise > 0`` (the training torques' noise, as a fraction of the candidate's own torque
RMS: the identification cases' convention) it is the *expected* error of a fit on noisy
torques: the bias above plus the noise's share. The fit is linear in the torques,
``c = G^-1 A^T y / M`` with ``G`` the regularised normal matrix, so white noise of standard
deviation ``sigma`` adds::

    E ||X (c_noisy - c)||^2 = sigma^2 / M^2 trace(G^-1 A^T A G^-1 X^T X)

to the squared error (``X`` the representative flights' regression matrix). A flight whose
torque is concentrated on one axis has a poor signal-to-noise ratio on the others, which the
noise-free bias does not see: the design for the bias alone (0.57 % noise free) predicts the
validation flights at 1.47 % under 1 % noise, worse than the default sum of sines (1.27 %).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from problems.excitation.information import (
    REFERENCE_LAMBDA,
    REFERENCE_MEMBERSHIPS,
    ReferenceClass,
    reference_normal,
)
from problems.quadrotor.fuzzy import stack_torques
from problems.quadrotor.physics import QuadrotorParams, inverse_dynamics
from problems.quadrotor.solve import column_scale

__all__ = ["RepresentativeFlights", "prediction_error"]

#: ``log10_prediction_error`` of a candidate whose reference fit fails (no information).
FAILED_LOG10_ERROR = 3.0


@dataclass(frozen=True)
class RepresentativeFlights:
    """The flights a design should predict: per flight its ``(q, dq, ddq)``, each ``(N, 3)``.

    Their torques are the nominal vehicle's (:meth:`torques`), as the candidates' are. The set
    counts, not the order nor the names: the flights are kept in the order of their content
    digests, so the same flights given in any order (or under other file names) give the same
    objective values to the last bit, and the same design.

    Raises:
        ValueError: no flights, a flight with a bad shape or non-finite values (named).
    """

    motions: tuple[tuple[str, np.ndarray, np.ndarray, np.ndarray], ...]

    def __post_init__(self) -> None:
        if not self.motions:
            raise ValueError("representative flights: expected at least one flight")
        for name, *arrays in self.motions:
            shapes = {np.shape(a) for a in arrays}
            if len(shapes) != 1 or len(next(iter(shapes))) != 2 or next(iter(shapes))[1] != 3:
                raise ValueError(
                    f"representative flight {name!r}: q, dq and ddq must share one shape "
                    f"(N, 3); got {[np.shape(a) for a in arrays]}"
                )
            if not all(np.all(np.isfinite(a)) for a in arrays):
                raise ValueError(f"representative flight {name!r}: non-finite angles or rates")
        object.__setattr__(self, "motions", tuple(sorted(self.motions, key=_motion_digest)))

    @classmethod
    def from_arrays(cls, flights: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]]):
        """From ``{name: (q, dq, ddq)}``."""
        return cls(
            tuple(
                (str(name), *(np.asarray(a, dtype=np.float64) for a in motion))
                for name, motion in flights.items()
            )
        )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m[0] for m in self.motions)

    def digest(self) -> str:
        """SHA-256 of the set of flights' samples, whatever their order and names (for
        checkpoints and documents)."""
        return hashlib.sha256("".join(map(_motion_digest, self.motions)).encode()).hexdigest()

    def joined(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)``, each ``(N_total, 3)``: the flights' samples one after another (the
        regression is sample by sample, so one matrix of them all is theirs stacked)."""
        return tuple(np.concatenate([m[k] for m in self.motions]) for k in (1, 2, 3))

    def torques(self, params: QuadrotorParams) -> np.ndarray:
        """``(3 N_total,)`` their exact torques for ``params``, stacked as the rows of ``A`` of
        :meth:`joined`."""
        return stack_torques(inverse_dynamics(*self.joined(), params))


def _motion_digest(motion: tuple) -> str:
    """SHA-256 of one ``(name, q, dq, ddq)``'s samples (the name left out)."""
    h = hashlib.sha256()
    for a in motion[1:]:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def prediction_error(
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    flights: RepresentativeFlights,
    params: QuadrotorParams,
    penalty: np.ndarray,
    lam: float = REFERENCE_LAMBDA,
    memberships: int = REFERENCE_MEMBERSHIPS,
    flight_torques: np.ndarray | None = None,
    noise: float = 0.0,
    lambdas: Sequence[float] | None = None,
    reference: ReferenceClass | None = None,
) -> float:
    """``log10`` of the relative RMS error of the reference fit on the candidate ``(q, dq,
    ddq)`` over ``flights`` (module docstring); :data:`FAILED_LOG10_ERROR` if the fit fails.

    Args:
        penalty: the smoothness penalty ``L`` of the reference structure.
        lam: the fit's strength (without ``lambdas``).
        flight_torques: ``flights.torques(params)``, if already computed.
        noise: the training torques' noise standard deviation as a fraction of the candidate's
            torque RMS; 0: the bias alone.
        lambdas: strengths to choose from: the error is the smallest over them, the strength
            that predicts best (as the identification's cross-validation aims to choose);
            None: ``lam`` alone.
        reference: the model class of the fit (``penalty`` must be its penalty); None: the
            paper's structure with ``memberships`` Zadeh memberships.
    """
    if reference is None:
        reference = ReferenceClass("zadeh", memberships)
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    try:
        A = reference.matrix(q, dq, ddq, ranges)
    except ValueError:  # an angle that does not move: its range is empty
        return FAILED_LOG10_ERROR
    y = stack_torques(inverse_dynamics(q, dq, ddq, params))
    m = A.shape[0]
    target = flights.torques(params) if flight_torques is None else flight_torques
    X = [reference.matrix(*flights.joined(), ranges)]
    gram, rhs, S = A.T @ A, A.T @ y / m, penalty.T @ penalty
    sigma2 = noise * noise * float(np.mean(y * y))
    strengths = (lam,) if lambdas is None else tuple(lambdas)
    best = _by_eigenvectors(gram / m, S, column_scale(A), rhs, X, target, sigma2 / m, strengths)
    if best is None:  # A^T A singular: factor each regularised normal matrix instead
        best = _by_factors(A, penalty, gram, S, rhs, X, target, sigma2 / (m * m), strengths)
    if not np.isfinite(best):
        return FAILED_LOG10_ERROR
    error = float(np.sqrt(best) / np.linalg.norm(target))
    return float(np.log10(error)) if error > 0 else -16.0


def _by_eigenvectors(H, S, scale, rhs, X, target, noise_weight, strengths) -> float | None:
    """The smallest expected squared error over ``strengths`` from one generalised
    eigendecomposition at the weakest strength ``l0``: ``S V = G0 V diag(mu)``, ``V^T G0 V = I``
    with ``G0 = H + l0 s S`` (``H = A^T A / M``). Then, for every strength ``l``,
    ``G(l)^-1 = V diag(d) V^T`` with ``d = 1 / (1 + (l - l0) s mu)``, so ``c = V (d * V^T r)``
    and the noise's share ``sigma^2 / M trace(G^-1 H G^-1 X^T X) = sigma^2 / M sum_i d_i^2
    (1 - l0 s mu_i) ||X v_i||^2``. None when ``G0`` is not positive definite."""
    base = min(strengths)
    try:
        mu, V = scipy.linalg.eigh(S, H + base * scale * S, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    mu = np.maximum(mu, 0.0)  # S is positive semi-definite; round-off only
    Z = np.concatenate([x @ V for x in X])
    z, reach = V.T @ rhs, np.einsum("ij,ij->j", Z, Z) * np.maximum(1.0 - base * scale * mu, 0.0)
    best = np.inf
    for strength in strengths:
        d = 1.0 / (1.0 + (strength - base) * scale * mu)
        squared = float(np.sum((Z @ (d * z) - target) ** 2))
        if noise_weight > 0:
            squared += noise_weight * float(np.sum(d * d * reach))
        if squared >= 0:  # NaN or a negative noise share: round-off garbage, no fit
            best = min(best, squared)
    return best


def _by_factors(A, penalty, gram, S, rhs, X, target, noise_weight, strengths) -> float:
    """The same by a Cholesky factor of each regularised normal matrix (``inf`` if none)."""
    reach = sum(x.T @ x for x in X) if noise_weight > 0 else None
    best = np.inf
    for strength in strengths:
        normal = reference_normal(A, penalty, strength, gram, S)
        try:
            factor = scipy.linalg.cho_factor(normal, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            continue
        c = scipy.linalg.cho_solve(factor, rhs, check_finite=False)
        squared = float(np.sum((np.concatenate([x @ c for x in X]) - target) ** 2))
        if noise_weight > 0:
            spread = scipy.linalg.cho_solve(factor, gram, check_finite=False)
            toward = scipy.linalg.cho_solve(factor, reach, check_finite=False)
            squared += noise_weight * float(np.sum(spread * toward.T))
        if squared >= 0:  # NaN or a negative noise share: round-off garbage, no fit
            best = min(best, squared)
    return best
