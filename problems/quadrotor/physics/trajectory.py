"""Reference trajectories for the quadrotor and differential flatness (Nemes 2016, eqs. 19-20).

A trajectory maps sample times ``t`` (shape ``(N,)``) to the attitude ``q = (phi, theta, psi)`` and
its first two time derivatives, each of shape ``(N, 3)``, via ``trajectory.angles(t, gravity)``.
Three kinds are provided (registry :data:`TRAJECTORIES`):

``"paper"``
    The paper's flat-output trajectory: x = y = z = r(t) and psi = 2 pi r(t), where r is the
    *crackle profile* of eq. 20: the 5th derivative c(t) = G (1 - cos(w t)) integrated five times
    with zero constants (note, section 2)::

        snap  s(t) = G (t - sin(w t)/w)
        jerk  j(t) = G (t^2/2 + (cos(w t) - 1)/w^2)
        acc   a(t) = G (t^3/6 + sin(w t)/w^3 - t/w^2)
        vel   v(t) = G (t^4/24 - (cos(w t) - 1)/w^4 - t^2/(2 w^2))
        pos   r(t) = G (t^5/120 - sin(w t)/w^5 + t/w^4 - t^3/(6 w^2))

    with w = 2 pi / T (our reading of the paper's undefined "natural dampened frequency") and G
    such that r(T) = 1, T = 3 s: the unit-cube diagonal with one full yaw turn. It is *not*
    rest-to-rest: the vehicle ends moving.
``"rest-to-rest"``
    The same path with r(t) = S(t/T), S the degree-11 polynomial with S(0) = 0, S(1) = 1 and all
    derivatives of orders 1..5 zero at both ends.
``"excitation"``
    Attitude given directly (no flatness): each angle is a sum of sines
    ``sum_k A_k sin(2 pi f_k t + p_k)``, psi optionally plus a constant-rate ramp
    ``yaw_rate * t`` (default 0); the defaults sweep (phi, theta) over about +-0.5 rad on
    incommensurate frequencies so the (phi, theta) plane is covered.

Flatness (the corrected eq. 19 of the note): with thrust vector ``n = (ddx, ddy, ddz + g)``,

    phi   = asin((ddx sin(psi) - ddy cos(psi)) / |n|)
    theta = atan2(ddx cos(psi) + ddy sin(psi), ddz + g)

(``atan2`` equals the paper's ``atan`` whenever ddz + g > 0 and inverts Z-Y-X Euler angles
exactly otherwise). The first and second time derivatives of phi and theta are obtained exactly
(to rounding) by propagating second-order Taylor jets (value, 1st, 2nd derivative) through these
formulas, using the analytic jerk, snap and yaw derivatives; no finite differences are involved.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from evo.messages import shown
from evo.registry import Registry

__all__ = [
    "Trajectory",
    "ScalarProfile",
    "CrackleProfile",
    "RestToRestProfile",
    "FlatOutputTrajectory",
    "ExcitationTrajectory",
    "flatness_attitude",
    "paper_trajectory",
    "rest_to_rest_trajectory",
    "excitation_trajectory",
    "TRAJECTORIES",
    "make_trajectory",
    "positive_number",
    "finite_number",
    "sample_times",
    "MAX_SAMPLES",
]


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _is_finite_number(value: object) -> bool:
    real = int | float | np.integer | np.floating
    return not isinstance(value, bool) and isinstance(value, real) and math.isfinite(value)


def positive_number(name: str, value: object) -> float:
    """``value`` as a float if it is a positive finite number; otherwise a ValueError naming it."""
    if not (_is_finite_number(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number; got {shown(value)}")
    return float(value)


def finite_number(name: str, value: object) -> float:
    """``value`` as a float if it is a finite number; otherwise a ValueError naming it."""
    if not _is_finite_number(value):
        raise ValueError(f"{name} must be a finite number; got {shown(value)}")
    return float(value)


def _times(t: np.ndarray | float) -> np.ndarray:
    a = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if a.ndim != 1:
        raise ValueError(f"t must be a 1-D array of sample times; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("t must contain only finite sample times")
    return a


def _max_order(max_order: int, limit: int | None = None) -> int:
    if isinstance(max_order, bool) or not isinstance(max_order, int | np.integer) or max_order < 0:
        raise ValueError(f"max_order must be a non-negative integer; got {max_order!r}")
    if limit is not None and max_order > limit:
        raise ValueError(f"max_order must be at most {limit} for this profile; got {max_order}")
    return int(max_order)


#: The most samples :func:`sample_times` produces (about 1 GB for a 13-column data set).
MAX_SAMPLES = 10_000_000


def sample_times(duration: float, dt: float) -> np.ndarray:
    """Sample times ``0, dt, 2 dt, ...`` up to ``duration`` inclusive, shape ``(N,)``.

    ``N = floor(duration / dt) + 1`` with a tolerance of 1e-9 samples, so ``duration = 3``,
    ``dt = 0.01`` gives the 301 samples ``0, 0.01, ..., 3``.
    """
    duration = positive_number("duration", duration)
    dt = positive_number("dt", dt)
    n = int(math.floor(duration / dt + 1e-9)) + 1
    if n > MAX_SAMPLES:
        raise ValueError(
            f"dt = {dt!r} is too small for duration = {duration!r}: {n} samples, more than the "
            f"limit of {MAX_SAMPLES}"
        )
    return np.arange(n, dtype=np.float64) * dt


# --------------------------------------------------------------------------------------------
# scalar profiles r(t): derivatives 0..max_order, analytic
# --------------------------------------------------------------------------------------------


@runtime_checkable
class ScalarProfile(Protocol):
    """A scalar motion profile r(t) going from r(0) = 0 to r(duration) = 1."""

    duration: float

    def derivatives(self, t: np.ndarray, max_order: int = 4) -> np.ndarray:
        """d^k r / dt^k for k = 0..max_order, shape ``(max_order + 1, N)``."""
        ...


@dataclass(frozen=True)
class CrackleProfile:
    """The paper's eq. 20: crackle c(t) = G (1 - cos(w t)) integrated five times.

    Args:
        duration: T [s]; r(T) = 1.
        omega: w [rad/s]; ``None`` means 2 pi / T.

    Derivatives of any order are analytic: for k <= 5 the formulas in the module docstring,
    for k > 5 the derivatives of -G cos(w t).
    """

    duration: float = 3.0
    omega: float | None = None
    gain: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration", positive_number("duration", self.duration))
        w = 2.0 * math.pi / self.duration if self.omega is None else self.omega
        object.__setattr__(self, "omega", positive_number("omega", w))
        unit = self._unit_derivatives(np.array([self.duration]), 0)[0, 0]
        if not (math.isfinite(unit) and unit != 0.0):
            raise ValueError(
                f"omega = {w!r} makes r(T) = 0 for G = 1, so no gain G reaches r(T) = 1; "
                "choose another omega"
            )
        object.__setattr__(self, "gain", 1.0 / unit)

    def _unit_derivatives(self, t: np.ndarray, max_order: int) -> np.ndarray:
        w = self.omega
        st, ct = np.sin(w * t), np.cos(w * t)
        rows = [
            t**5 / 120 - st / w**5 + t / w**4 - t**3 / (6 * w**2),  # position
            t**4 / 24 - (ct - 1) / w**4 - t**2 / (2 * w**2),  # velocity
            t**3 / 6 + st / w**3 - t / w**2,  # acceleration
            t**2 / 2 + (ct - 1) / w**2,  # jerk
            t - st / w,  # snap
            1 - ct,  # crackle
        ]
        for k in range(6, max_order + 1):
            # d^k/dt^k of -cos(w t) for k >= 1 is -w^k cos(w t + k pi / 2); here order k-5
            m = k - 5
            rows.append(-(w**m) * np.cos(w * t + m * math.pi / 2))
        return np.stack(rows[: max_order + 1])

    def derivatives(self, t: np.ndarray, max_order: int = 4) -> np.ndarray:
        """d^k r / dt^k for k = 0..max_order, shape ``(max_order + 1, N)``."""
        return self.gain * self._unit_derivatives(_times(t), _max_order(max_order))


# Coefficients of S(s) = s^6 sum_k C(5+k, k) C(11, 5-k) (-s)^k: the unique degree-11 polynomial
# with S(0) = 0, S(1) = 1 and derivatives 1..5 zero at s = 0 and s = 1.
_REST_TO_REST_COEFFS = np.zeros(12)
for _k in range(6):
    _REST_TO_REST_COEFFS[6 + _k] = (-1) ** _k * math.comb(5 + _k, _k) * math.comb(11, 5 - _k)
del _k


@dataclass(frozen=True)
class RestToRestProfile:
    """r(t) = S(t / T) with S the degree-11 polynomial that is rest-to-rest up to the 5th derivative.

    For t outside [0, T] the profile holds its end value (0 before, 1 after) with zero
    derivatives, which is consistent with the boundary conditions up to order 5.
    """

    duration: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration", positive_number("duration", self.duration))

    def derivatives(self, t: np.ndarray, max_order: int = 4) -> np.ndarray:
        """d^k r / dt^k for k = 0..max_order, shape ``(max_order + 1, N)``."""
        t = _times(t)
        max_order = _max_order(max_order)
        s = np.clip(t / self.duration, 0.0, 1.0)
        inside = (t > 0) & (t < self.duration)
        poly = np.polynomial.Polynomial(_REST_TO_REST_COEFFS)
        out = np.empty((max_order + 1, t.size))
        for k in range(max_order + 1):
            dk = poly.deriv(k)(s) / self.duration**k if k else poly(s)
            out[k] = dk if k == 0 else np.where(inside, dk, 0.0)
        return out


# --------------------------------------------------------------------------------------------
# second-order Taylor jets: (f, f', f'') propagated exactly through elementary functions
# --------------------------------------------------------------------------------------------

_Jet = tuple[np.ndarray, np.ndarray, np.ndarray]


def _jet_mul(a: _Jet, b: _Jet) -> _Jet:
    return (a[0] * b[0], a[1] * b[0] + a[0] * b[1], a[2] * b[0] + 2 * a[1] * b[1] + a[0] * b[2])


def _jet_add(a: _Jet, b: _Jet, sign: float = 1.0) -> _Jet:
    return (a[0] + sign * b[0], a[1] + sign * b[1], a[2] + sign * b[2])


def _jet_sin_cos(x: _Jet) -> tuple[_Jet, _Jet]:
    s, c = np.sin(x[0]), np.cos(x[0])
    x1sq = x[1] ** 2
    return (s, c * x[1], c * x[2] - s * x1sq), (c, -s * x[1], -s * x[2] - c * x1sq)


def _jet_sqrt(x: _Jet) -> _Jet:
    y0 = np.sqrt(x[0])
    y1 = x[1] / (2 * y0)
    return (y0, y1, (x[2] - 2 * y1**2) / (2 * y0))


def _jet_div(a: _Jet, b: _Jet) -> _Jet:
    q0 = a[0] / b[0]
    q1 = (a[1] - q0 * b[1]) / b[0]
    return (q0, q1, (a[2] - 2 * q1 * b[1] - q0 * b[2]) / b[0])


def _jet_asin(x: _Jet) -> _Jet:
    one_minus = 1.0 - x[0] ** 2
    root = np.sqrt(one_minus)
    return (np.arcsin(x[0]), x[1] / root, x[2] / root + x[0] * x[1] ** 2 / (one_minus * root))


def _jet_atan2(y: _Jet, x: _Jet) -> _Jet:
    r2 = y[0] ** 2 + x[0] ** 2
    num = x[0] * y[1] - y[0] * x[1]
    dnum = x[0] * y[2] - y[0] * x[2]  # the x1 y1 terms cancel
    dr2 = 2 * (y[0] * y[1] + x[0] * x[1])
    return (np.arctan2(y[0], x[0]), num / r2, (dnum * r2 - num * dr2) / r2**2)


def flatness_attitude(
    position_derivatives: np.ndarray, yaw_derivatives: np.ndarray, gravity: float = 9.81
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Attitude from the flat outputs (corrected eq. 19) with exact 1st and 2nd derivatives.

    Args:
        position_derivatives: ``(K, N, 3)`` with K >= 5: derivatives 0..4 of (x, y, z)
            (only acceleration, jerk and snap, orders 2..4, are used).
        yaw_derivatives: ``(K, N)`` with K >= 3: psi, dpsi, ddpsi (further orders ignored).
        gravity: g [m/s^2].

    Returns:
        ``(q, dq, ddq)``, each ``(N, 3)`` ordered (phi, theta, psi).

    Raises:
        ValueError: bad shapes, or a sample in free fall (zero thrust vector: no attitude).
    """
    p = np.asarray(position_derivatives, dtype=np.float64)
    y = np.asarray(yaw_derivatives, dtype=np.float64)
    if p.ndim != 3 or p.shape[0] < 5 or p.shape[2] != 3:
        raise ValueError(
            "position_derivatives must have shape (K >= 5, N, 3) holding derivatives 0..4 of "
            f"(x, y, z); got shape {p.shape}"
        )
    if y.ndim != 2 or y.shape[0] < 3 or y.shape[1] != p.shape[1]:
        raise ValueError(
            f"yaw_derivatives must have shape (K >= 3, {p.shape[1]}) holding psi, dpsi, ddpsi; "
            f"got shape {y.shape}"
        )
    g = positive_number("gravity", gravity)
    ax: _Jet = (p[2, :, 0], p[3, :, 0], p[4, :, 0])
    ay: _Jet = (p[2, :, 1], p[3, :, 1], p[4, :, 1])
    az: _Jet = (p[2, :, 2] + g, p[3, :, 2], p[4, :, 2])  # ddz + g
    psi: _Jet = (y[0], y[1], y[2])
    sin_psi, cos_psi = _jet_sin_cos(psi)
    # thrust direction in the yaw-rotated frame
    u = _jet_add(_jet_mul(ax, sin_psi), _jet_mul(ay, cos_psi), sign=-1.0)
    v = _jet_add(_jet_mul(ax, cos_psi), _jet_mul(ay, sin_psi))
    norm_squared = _jet_add(_jet_add(_jet_mul(ax, ax), _jet_mul(ay, ay)), _jet_mul(az, az))
    vanishing = np.flatnonzero(norm_squared[0] <= (1e-12 * g) ** 2)
    if vanishing.size:
        raise ValueError(
            "the thrust vector (ddx, ddy, ddz + g) vanishes (free fall), so the attitude is "
            f"undefined; first at sample {vanishing[0]}"
        )
    norm = _jet_sqrt(norm_squared)
    phi = _jet_asin(_jet_div(u, norm))
    theta = _jet_atan2(v, az)
    q, dq, ddq = (np.stack([phi[k], theta[k], psi[k]], axis=1) for k in range(3))
    return q, dq, ddq


# --------------------------------------------------------------------------------------------
# trajectories
# --------------------------------------------------------------------------------------------


@runtime_checkable
class Trajectory(Protocol):
    """Anything that gives the attitude and its first two derivatives at sample times."""

    duration: float

    def angles(
        self, t: np.ndarray, gravity: float = 9.81
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at times ``t`` (shape ``(N,)``), each ``(N, 3)`` (phi, theta, psi)."""
        ...


@dataclass(frozen=True)
class FlatOutputTrajectory:
    """Position ``displacement * r(t)`` and yaw ``yaw_displacement * r(t)`` for a scalar profile r.

    Args:
        profile: the scalar profile r (0 -> 1 over ``profile.duration``).
        displacement: final (x, y, z) [m]; default the unit-cube diagonal (1, 1, 1).
        yaw_displacement: final psi [rad]; default one full turn 2 pi.
    """

    profile: ScalarProfile
    displacement: tuple[float, float, float] = (1.0, 1.0, 1.0)
    yaw_displacement: float = 2.0 * math.pi

    def __post_init__(self) -> None:
        d = np.asarray(self.displacement, dtype=np.float64)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise ValueError(
                f"displacement must be three finite numbers (x, y, z); got {self.displacement!r}"
            )
        object.__setattr__(self, "displacement", tuple(float(v) for v in d))
        if not math.isfinite(float(self.yaw_displacement)):
            raise ValueError(f"yaw_displacement must be finite; got {self.yaw_displacement!r}")
        object.__setattr__(self, "yaw_displacement", float(self.yaw_displacement))

    @property
    def duration(self) -> float:
        return self.profile.duration

    def position(self, t: np.ndarray, max_order: int = 4) -> np.ndarray:
        """Derivatives 0..max_order of (x, y, z), shape ``(max_order + 1, N, 3)``."""
        r = self.profile.derivatives(t, max_order)
        return r[:, :, None] * np.asarray(self.displacement)[None, None, :]

    def yaw(self, t: np.ndarray, max_order: int = 4) -> np.ndarray:
        """Derivatives 0..max_order of psi, shape ``(max_order + 1, N)``."""
        return self.yaw_displacement * self.profile.derivatives(t, max_order)

    def angles(
        self, t: np.ndarray, gravity: float = 9.81
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` by flatness (:func:`flatness_attitude`), each ``(N, 3)``."""
        return flatness_attitude(self.position(t, 4), self.yaw(t, 2), gravity)


def _sine_terms(name: str, values: Sequence[float] | float) -> np.ndarray:
    a = np.atleast_1d(np.asarray(values, dtype=np.float64))
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a non-empty sequence of finite numbers; got {values!r}")
    return a


@dataclass(frozen=True)
class ExcitationTrajectory:
    """Attitude as sums of sines: ``angle_i(t) = sum_k A_ik sin(2 pi f_ik t + p_ik)``, and psi
    plus the ramp ``yaw_rate * t``.

    Each of ``amplitudes``, ``frequencies`` [Hz] and ``phases`` [rad] is a triple (phi, theta,
    psi) of equal-length sequences; ``yaw_rate`` [rad/s] is a constant yaw rate added to psi
    (psi is no input of the inertia matrix, so a steady turn needs no torque by itself; the
    Coriolis and centripetal torques it causes with the other angles' motion do). Defaults:
    phi and theta each 0.3 and 0.2 rad on incommensurate frequencies (|phi|, |theta| <= 0.5
    rad, Lissajous coverage of the plane), psi 1.0 and 0.5 rad, zero phases (so q(0) = 0), no
    ramp, 10 s.
    """

    duration: float = 10.0
    amplitudes: tuple[Sequence[float], Sequence[float], Sequence[float]] = (
        (0.3, 0.2),
        (0.3, 0.2),
        (1.0, 0.5),
    )
    frequencies: tuple[Sequence[float], Sequence[float], Sequence[float]] = (
        (0.31, 0.73),
        (0.43, 0.97),
        (0.17, 0.53),
    )
    phases: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration", positive_number("duration", self.duration))
        object.__setattr__(self, "yaw_rate", finite_number("yaw_rate", self.yaw_rate))
        for name in ("amplitudes", "frequencies", "phases"):
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) != 3:
                raise ValueError(
                    f"{name} must be three sequences (phi, theta, psi); got {len(value)} entries"
                )
            object.__setattr__(
                self,
                name,
                tuple(tuple(_sine_terms(f"{name}[{i}]", v).tolist()) for i, v in enumerate(value)),
            )
        phases = self.phases or tuple((0.0,) * len(a) for a in self.amplitudes)
        object.__setattr__(self, "phases", phases)
        for i, axis in enumerate(("phi", "theta", "psi")):
            n = {len(self.amplitudes[i]), len(self.frequencies[i]), len(self.phases[i])}
            if len(n) != 1:
                raise ValueError(
                    f"amplitudes, frequencies and phases for {axis} must have equal lengths; "
                    f"got {len(self.amplitudes[i])}, {len(self.frequencies[i])}, "
                    f"{len(self.phases[i])}"
                )
        if any(f <= 0 for freqs in self.frequencies for f in freqs):
            raise ValueError(f"frequencies must be positive (Hz); got {self.frequencies!r}")

    def angle_derivatives(self, t: np.ndarray, max_order: int = 2) -> np.ndarray:
        """Derivatives 0..max_order of (phi, theta, psi), shape ``(max_order + 1, N, 3)``."""
        t = _times(t)
        max_order = _max_order(max_order)
        out = np.empty((max_order + 1, t.size, 3))
        for i in range(3):
            a = np.asarray(self.amplitudes[i])
            w = 2.0 * math.pi * np.asarray(self.frequencies[i])
            arg = t[:, None] * w[None, :] + np.asarray(self.phases[i])[None, :]
            for k in range(max_order + 1):
                # d^k/dt^k sin(w t + p) = w^k sin(w t + p + k pi / 2)
                out[k, :, i] = np.sin(arg + k * math.pi / 2) @ (a * w**k)
        if self.yaw_rate:  # the ramp: psi += r t, dpsi += r, higher derivatives unchanged
            out[0, :, 2] += self.yaw_rate * t
            if max_order >= 1:
                out[1, :, 2] += self.yaw_rate
        return out

    def angles(
        self, t: np.ndarray, gravity: float = 9.81
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)``, each ``(N, 3)``; ``gravity`` is unused (attitude is prescribed)."""
        d = self.angle_derivatives(t, 2)
        return d[0], d[1], d[2]


def paper_trajectory(duration: float = 3.0, omega: float | None = None) -> FlatOutputTrajectory:
    """The paper's trajectory: x = y = z = r(t), psi = 2 pi r(t), r the crackle profile (eq. 20)."""
    return FlatOutputTrajectory(CrackleProfile(duration=duration, omega=omega))


def rest_to_rest_trajectory(
    duration: float = 3.0,
    displacement: tuple[float, float, float] = (1.0, 1.0, 1.0),
    yaw_displacement: float = 2.0 * math.pi,
) -> FlatOutputTrajectory:
    """The paper's path on the degree-11 rest-to-rest profile (derivatives 1..5 zero at ends)."""
    return FlatOutputTrajectory(RestToRestProfile(duration), displacement, yaw_displacement)


def excitation_trajectory(
    duration: float = 10.0,
    amplitudes: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None,
    frequencies: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None,
    phases: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None,
    yaw_rate: float = 0.0,
) -> ExcitationTrajectory:
    """Sums of sines in phi, theta, psi and a yaw ramp (see :class:`ExcitationTrajectory`)."""
    kwargs: dict[str, object] = {"duration": duration, "phases": phases, "yaw_rate": yaw_rate}
    if amplitudes is not None:
        kwargs["amplitudes"] = amplitudes
    if frequencies is not None:
        kwargs["frequencies"] = frequencies
    return ExcitationTrajectory(**kwargs)  # type: ignore[arg-type]


#: Trajectory factories by name; each accepts ``duration`` (``None`` = its default) and options.
TRAJECTORIES: Registry[Callable[..., Trajectory]] = Registry("trajectory", "trajectories")
TRAJECTORIES.register("paper", paper_trajectory)
TRAJECTORIES.register("rest-to-rest", rest_to_rest_trajectory)
TRAJECTORIES.register("excitation", excitation_trajectory)


def make_trajectory(name: str, duration: float | None = None, **options: object) -> Trajectory:
    """Build a registered trajectory by name.

    Args:
        name: one of :data:`TRAJECTORIES` (``"paper"``, ``"rest-to-rest"``, ``"excitation"``).
        duration: T [s]; ``None`` keeps the trajectory's default (3 s, 3 s, 10 s). For the flat
            trajectories this rescales the profile (r(T) = 1 at the new T); for ``"excitation"``
            it is just the length of the sampled window.
        **options: further keyword arguments of the factory; unknown ones are an error.

    Raises:
        ValueError: unknown name (lists the valid ones) or unknown option.
    """
    factory = TRAJECTORIES.get(name)
    accepted = set(inspect.signature(factory).parameters) - {"duration"}
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise ValueError(
            f"unknown option(s) {unknown} for trajectory {name!r}; valid: {sorted(accepted)}"
        )
    if duration is not None:
        options["duration"] = duration
    return factory(**options)
