"""The search space of the excitation design: limits, and sum-of-sines parameters <-> genes.

An excitation is an attitude trajectory given directly as sums of sines (the ``"excitation"``
trajectory of :mod:`problems.quadrotor.physics.trajectory`)::

    angle_i(t) = sum_k A_ik sin(2 pi f_ik t + p_ik),     i in (phi, theta, psi), k = 1..K,

and psi optionally plus a constant-rate ramp ``r t`` (``yaw_ramp``), flown for ``duration``
seconds and sampled every ``dt``. :class:`ExcitationLimits` bounds it (angles, rates,
frequencies, duration); :class:`SineCodec` maps ``9 K`` integer genes, three per term
(amplitude, frequency, phase) and angle by angle, and with the ramp one more gene at the end,
linearly onto

    A_ik in [0, angle limit],   f_ik in [min_frequency, max_frequency],   p_ik in [0, 2 pi),
    r in [0, max_yaw_rate].

Why a ramp: psi is no input of the inertia matrix D(q), so a steady turn needs no yaw torque
by itself, while the yaw rate enters the Coriolis and centripetal torques the identification
fits; a sum of sines reaches a yaw rate only with a yaw torque about ``A (2 pi f)^2``, which
the rotors bound. Only ``r >= 0`` is searched: the mirror image in the body's x-z plane
(``phi, psi -> -phi, -psi``, a phase shift of pi of their sines) turns the other way and is
the same flight for the rigid body, the rotors and the symmetric reference partitions.
Measured, the ramp lowers the D-criterion and raises the models' test error
(docs/excitation.md), so it is off by default.

The amplitude range alone does not keep a sum of K terms within the angle limit: that, the
rate limit and the rotors' authority are constraints of the problem
(:mod:`problems.excitation.problem`), so the search may use large amplitudes where the phases
keep the peaks apart.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from evo.messages import shown
from problems.quadrotor.physics import (
    ExcitationTrajectory,
    finite_number,
    positive_number,
    sample_times,
)

__all__ = [
    "AXES",
    "ExcitationLimits",
    "SineExcitation",
    "SineCodec",
    "GENES_PER_TERM",
    "RAMP_MAX_YAW_RATE",
]

#: The excited angles, in gene order.
AXES = ("phi", "theta", "psi")
#: Genes per sine term: amplitude, frequency, phase.
GENES_PER_TERM = 3
#: The default yaw-rate limit with the ramp [rad/s]: 200 deg/s, the yaw-rate limit of a common
#: multicopter flight controller (PX4's ``MC_YAWRATE_MAX`` default). The rigid body itself sets
#: none: a steady turn needs no torque, and the spin-up before the window at the hover's yaw
#: authority ``b m g / k`` (1.3 N m for the default mixer, Iz 0.9 kg m^2) takes about 2.4 s.
RAMP_MAX_YAW_RATE = math.radians(200.0)


@dataclass(frozen=True)
class ExcitationLimits:
    """What a designed excitation must respect (SI units, radians).

    Attributes:
        duration: flight time T [s] (fixed, not searched).
        dt: sample spacing [s]; samples ``0, dt, ..., T``.
        terms: K, sine terms per angle.
        max_angle: limit on |phi| and |theta| [rad].
        max_yaw: limit on |psi| without the ramp (the sines' part of psi) [rad].
        max_rate: limit on |dphi|, |dtheta| [rad/s].
        max_yaw_rate: limit on |dpsi|, ramp included [rad/s]; None: with the ramp
            :data:`RAMP_MAX_YAW_RATE` (a flight controller's yaw-rate limit), without it
            ``max_rate`` (the former limit: the sines' psi rate bound like the others).
        min_frequency, max_frequency: the frequency band [Hz] of every term.
        yaw_ramp: whether the search has the ramp gene (r in [0, max_yaw_rate]); without it
            the genome is the ``9 K`` sine genes alone.
    """

    duration: float = 10.0
    dt: float = 0.02
    terms: int = 3
    max_angle: float = 0.5
    max_yaw: float = 1.0
    max_rate: float = 2.0
    min_frequency: float = 0.1
    max_frequency: float = 1.0
    max_yaw_rate: float | None = None
    yaw_ramp: bool = False

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("duration", "dt", "max_angle", "max_yaw", "max_rate"):
            object.__setattr__(self, name, positive_number(f"{owner}.{name}", getattr(self, name)))
        if not isinstance(self.yaw_ramp, bool | np.bool_):
            raise ValueError(f"{owner}.yaw_ramp must be True or False; got {shown(self.yaw_ramp)}")
        object.__setattr__(self, "yaw_ramp", bool(self.yaw_ramp))
        if self.max_yaw_rate is None:
            default = RAMP_MAX_YAW_RATE if self.yaw_ramp else self.max_rate
            object.__setattr__(self, "max_yaw_rate", default)
        object.__setattr__(
            self, "max_yaw_rate", positive_number(f"{owner}.max_yaw_rate", self.max_yaw_rate)
        )
        for name in ("min_frequency", "max_frequency"):
            object.__setattr__(self, name, positive_number(f"{owner}.{name}", getattr(self, name)))
        if isinstance(self.terms, bool) or not isinstance(self.terms, int | np.integer):
            raise ValueError(f"{owner}.terms must be an integer in [1, 8]; got {shown(self.terms)}")
        if not 1 <= self.terms <= 8:
            raise ValueError(f"{owner}.terms must be an integer in [1, 8]; got {shown(self.terms)}")
        object.__setattr__(self, "terms", int(self.terms))
        if self.min_frequency >= self.max_frequency:
            raise ValueError(
                f"{owner}.min_frequency ({self.min_frequency:g} Hz) must be below max_frequency "
                f"({self.max_frequency:g} Hz)"
            )
        if self.max_angle >= math.pi / 2:
            raise ValueError(
                f"{owner}.max_angle must be below pi/2 (the Z-Y-X gimbal lock at theta = +-pi/2); "
                f"got {self.max_angle:g}"
            )
        if self.dt >= self.duration:
            raise ValueError(
                f"{owner}.dt ({self.dt:g} s) must be shorter than the duration ({self.duration:g} s)"
            )

    @property
    def angle_limits(self) -> np.ndarray:
        """``(3,)`` the limit on |phi|, |theta|, |psi|."""
        return np.array([self.max_angle, self.max_angle, self.max_yaw])

    @property
    def rate_limits(self) -> np.ndarray:
        """``(3,)`` the limit on |dphi|, |dtheta|, |dpsi|."""
        return np.array([self.max_rate, self.max_rate, self.max_yaw_rate])

    def times(self) -> np.ndarray:
        """The sample times ``(N,)``."""
        return sample_times(self.duration, self.dt)

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return asdict(self)


@dataclass(frozen=True)
class SineExcitation:
    """One sum-of-sines excitation: ``(3, K)`` amplitudes [rad], frequencies [Hz], phases [rad],
    and a constant yaw rate ``yaw_rate`` [rad/s] added to psi (default 0: none).

    Rows are (phi, theta, psi), columns the K terms.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray
    duration: float
    dt: float
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        shape = None
        for name in ("amplitudes", "frequencies", "phases"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.ndim != 2 or a.shape[0] != 3 or a.shape[1] < 1 or not np.all(np.isfinite(a)):
                raise ValueError(
                    f"SineExcitation.{name} must be finite numbers, one row per angle (phi, "
                    f"theta, psi) and one column per term; got shape {a.shape}"
                )
            if shape is not None and a.shape != shape:
                raise ValueError(
                    f"SineExcitation.{name} has shape {a.shape}; the amplitudes have {shape}"
                )
            shape = a.shape
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if np.any(self.amplitudes < 0):
            raise ValueError("SineExcitation.amplitudes must be >= 0")
        if np.any(self.frequencies <= 0):
            raise ValueError("SineExcitation.frequencies must be > 0 (Hz)")
        object.__setattr__(
            self, "duration", positive_number("SineExcitation.duration", self.duration)
        )
        object.__setattr__(self, "dt", positive_number("SineExcitation.dt", self.dt))
        object.__setattr__(
            self, "yaw_rate", finite_number("SineExcitation.yaw_rate", self.yaw_rate)
        )

    @property
    def terms(self) -> int:
        """K, terms per angle."""
        return int(self.amplitudes.shape[1])

    def trajectory(self) -> ExcitationTrajectory:
        """The :class:`~problems.quadrotor.physics.trajectory.ExcitationTrajectory` it describes."""
        return ExcitationTrajectory(
            duration=self.duration,
            amplitudes=tuple(tuple(row) for row in self.amplitudes.tolist()),
            frequencies=tuple(tuple(row) for row in self.frequencies.tolist()),
            phases=tuple(tuple(row) for row in self.phases.tolist()),
            yaw_rate=self.yaw_rate,
        )

    def yaw_ramp(self) -> np.ndarray:
        """``(N,)`` the ramp's part of psi, ``yaw_rate * t``, at the sample times."""
        return self.yaw_rate * self.times()

    def times(self) -> np.ndarray:
        """The sample times ``(N,)``."""
        return sample_times(self.duration, self.dt)

    def motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at the sample times, each ``(N, 3)``."""
        return self.trajectory().angles(self.times())


class SineCodec:
    """Integer genes ``(B, n_genes)`` <-> sum-of-sines parameters within :class:`ExcitationLimits`.

    Gene order: for each angle (phi, theta, psi), for each term k, (amplitude, frequency,
    phase); then, with ``limits.yaw_ramp``, the yaw rate (``n_genes = 9 K + 1``, else ``9 K``).
    A gene g of ``bits`` bits maps to ``lo + (hi - lo) g / (2**bits - 1)``; phases use
    ``[0, 2 pi)`` (``2 pi g / 2**bits``, so 0 and 2 pi are not both representable), the yaw
    rate ``[0, max_yaw_rate]``.

    Args:
        limits: the ranges.
        bits: bits per gene.
    """

    def __init__(self, limits: ExcitationLimits, bits: int = 12) -> None:
        if isinstance(bits, bool) or not isinstance(bits, int) or not 2 <= bits <= 30:
            raise ValueError(f"bits must be an integer in [2, 30]; got {shown(bits)}")
        self.limits = limits
        self.bits = bits
        self.top = (1 << bits) - 1
        self.n_sine_genes = len(AXES) * limits.terms * GENES_PER_TERM
        self.n_genes = self.n_sine_genes + int(limits.yaw_ramp)

    def _checked(self, genes: np.ndarray) -> np.ndarray:
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        if g.ndim != 2 or g.shape[1] != self.n_genes:
            ramp = " + the yaw rate" if self.limits.yaw_ramp else ""
            raise ValueError(
                f"genes must have shape (batch, {self.n_genes}) (3 angles x {self.limits.terms} "
                f"terms x amplitude, frequency, phase{ramp}); got shape {np.shape(genes)}"
            )
        if g.size and (g.min() < 0 or g.max() > self.top):
            raise ValueError(f"genes must be integers in [0, {self.top}]")
        return g.astype(np.float64)

    def decode(self, genes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(amplitudes, frequencies, phases)``, each ``(B, 3, K)``, of genes ``(B, n_genes)``."""
        g = self._checked(genes)[:, : self.n_sine_genes]
        g = g.reshape(g.shape[0], len(AXES), self.limits.terms, GENES_PER_TERM)
        u = g / self.top
        lim = self.limits
        amplitudes = u[..., 0] * lim.angle_limits[None, :, None]
        frequencies = lim.min_frequency + u[..., 1] * (lim.max_frequency - lim.min_frequency)
        phases = 2.0 * math.pi * g[..., 2] / (self.top + 1)
        return amplitudes, frequencies, phases

    def yaw_rates(self, genes: np.ndarray) -> np.ndarray:
        """``(B,)`` the ramp's yaw rates [rad/s] of genes ``(B, n_genes)`` (0 without the gene)."""
        g = self._checked(genes)
        if not self.limits.yaw_ramp:
            return np.zeros(g.shape[0])
        return g[:, -1] / self.top * self.limits.max_yaw_rate

    def excitation(self, genes: np.ndarray) -> SineExcitation:
        """The excitation of one gene vector ``(n_genes,)``."""
        genes = np.asarray(genes)[None, :] if np.ndim(genes) == 1 else genes
        a, f, p = self.decode(genes)
        if a.shape[0] != 1:
            raise ValueError(f"excitation() takes one gene vector; got {a.shape[0]}")
        rate = float(self.yaw_rates(genes)[0])
        return SineExcitation(a[0], f[0], p[0], self.limits.duration, self.limits.dt, rate)

    def encode(self, excitation: SineExcitation) -> np.ndarray:
        """The nearest genes ``(n_genes,)`` of an excitation (values outside the ranges are
        clipped; a yaw rate without the ramp gene is an error)."""
        if excitation.terms != self.limits.terms:
            raise ValueError(
                f"the excitation has {excitation.terms} terms per angle; the codec {self.limits.terms}"
            )
        lim = self.limits
        u = np.empty((len(AXES), lim.terms, 3))
        u[..., 0] = excitation.amplitudes / lim.angle_limits[:, None]
        u[..., 1] = (excitation.frequencies - lim.min_frequency) / (
            lim.max_frequency - lim.min_frequency
        )
        genes = np.rint(np.clip(u, 0.0, 1.0) * self.top)
        genes[..., 2] = np.rint(
            np.mod(excitation.phases, 2 * math.pi) / (2 * math.pi) * (self.top + 1)
        )
        genes[..., 2] = np.mod(genes[..., 2], self.top + 1)
        genes = genes.astype(np.int64).reshape(-1)
        if not lim.yaw_ramp:
            if excitation.yaw_rate != 0:
                raise ValueError(
                    f"the excitation has yaw_rate {excitation.yaw_rate:g} rad/s; the codec has no "
                    "ramp gene (ExcitationLimits.yaw_ramp is False)"
                )
            return genes
        rate = np.rint(np.clip(excitation.yaw_rate / lim.max_yaw_rate, 0.0, 1.0) * self.top)
        return np.append(genes, np.int64(rate))
