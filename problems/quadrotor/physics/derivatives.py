"""Rates and accelerations estimated from sampled signals (issue 13, item 2).

A flight log has attitudes, not their derivatives. The identification needs ``dq`` and ``ddq``,
and how they are estimated decides the result: a Savitzky-Golay window too short passes the
attitude noise (amplified by ``1 / dt^2`` in the acceleration), one too long flattens the motion.
Two smoothers are offered:

- ``"savgol"``: Savitzky-Golay (local least-squares polynomials of degree ``order`` over
  ``window`` samples). Needs uniform sampling. The coefficients are computed here on the
  abscissa scaled to [-1, 1]: ``scipy.signal.savgol_coeffs`` fits in unscaled sample offsets,
  whose powers overflow the conditioning for long windows (window 201, order 7: its second
  derivative of a unit sine is off by 71; here by 1e-6). The ``window // 2`` samples at each end,
  where no centred window exists, are dropped.
- ``"spline"``: the cubic smoothing spline of ``scipy.interpolate.make_smoothing_spline``, with
  its smoothing ``lam`` chosen per channel by generalised cross-validation (GCV) when not
  given (SciPy does not return the value it chose). Handles
  irregular sampling. :data:`SPLINE_EDGE_FRACTION` of the samples at each end are dropped (the
  natural boundary conditions bias the second derivative there).

``"auto"`` (the default of ``experiments.identify``) chooses among :func:`candidate_settings` by the
torque-fit error on held-out time blocks (:mod:`problems.quadrotor.derivative_choice`).

Settings are written ``METHOD[:key=value,...]``: ``savgol:window=81,order=5`` (samples),
``savgol:seconds=0.4,order=5`` (the window in seconds), ``spline``,
``spline:lam=1e-6``, ``auto``.

:func:`difference_noise_std` estimates the white-noise level of a densely sampled smooth signal
from its high-order differences (for the noise floor reported by the identification).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.interpolate
import scipy.ndimage

from problems.quadrotor.physics.option_text import parse_option_text

__all__ = [
    "DERIVATIVE_METHODS",
    "SPLINE_EDGE_FRACTION",
    "SAMPLING_TOLERANCE",
    "DerivativeSettings",
    "SmoothedSignal",
    "parse_derivatives",
    "sampling_interval",
    "savgol_coefficients",
    "smooth_signal",
    "candidate_settings",
    "difference_noise_std",
]

DERIVATIVE_METHODS = ("auto", "savgol", "spline")
#: Fraction of the samples dropped at each end of a smoothing-spline estimate.
SPLINE_EDGE_FRACTION = 0.02
#: Largest deviation of a sampling interval from the median, as a fraction of it, that still
#: counts as uniform sampling.
SAMPLING_TOLERANCE = 1e-3


@dataclass(frozen=True)
class DerivativeSettings:
    """How derivatives are estimated (see the module docstring).

    Attributes:
        method: ``"auto"``, ``"savgol"`` or ``"spline"``.
        window: Savitzky-Golay window in samples (odd, > ``order``); savgol only.
        order: Savitzky-Golay polynomial degree, 2..12; savgol only.
        lam: smoothing-spline strength (> 0); None = chosen by GCV; spline only.
        seconds: Savitzky-Golay window in seconds instead of ``window`` (savgol only): each log
            gets the odd number of samples nearest to it, so one setting smooths logs sampled
            at different rates alike (a training log's choice applied to a test log).
    """

    method: str = "auto"
    window: int | None = None
    order: int | None = None
    lam: float | None = None
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.method not in DERIVATIVE_METHODS:
            raise ValueError(
                f"derivative method must be one of {', '.join(DERIVATIVE_METHODS)}; "
                f"got {self.method!r}"
            )
        if self.method == "savgol":
            order = 5 if self.order is None else self.order
            if isinstance(order, bool) or not isinstance(order, int) or not 2 <= order <= 12:
                raise ValueError(f"savgol order must be an integer in 2..12; got {order!r}")
            if self.seconds is not None:
                seconds = self.seconds
                if self.window is not None or not (
                    isinstance(seconds, int | float)
                    and not isinstance(seconds, bool)
                    and math.isfinite(seconds)
                    and seconds > 0
                ):
                    raise ValueError(
                        "savgol seconds must be a positive number of seconds, given instead of "
                        f"window; got seconds={seconds!r}, window={self.window!r}"
                    )
                object.__setattr__(self, "seconds", float(seconds))
            elif (
                isinstance(window := self.window, bool)
                or not isinstance(window, int)
                or window % 2 == 0
                or window <= order
            ):
                raise ValueError(
                    f"savgol window must be an odd number of samples > order ({order}); "
                    f"got {window!r}"
                )
            object.__setattr__(self, "order", order)
        elif self.window is not None or self.order is not None or self.seconds is not None:
            raise ValueError(
                f"window, seconds and order are savgol options; method is {self.method!r}"
            )
        if self.lam is not None:
            if self.method != "spline":
                raise ValueError(f"lam is a spline option; method is {self.method!r}")
            if not (isinstance(self.lam, int | float) and math.isfinite(self.lam) and self.lam > 0):
                raise ValueError(f"spline lam must be a positive number; got {self.lam!r}")
            object.__setattr__(self, "lam", float(self.lam))

    def spec(self) -> str:
        """The settings as text that :func:`parse_derivatives` reads back."""
        if self.method == "savgol" and self.seconds is not None:
            return f"savgol:seconds={self.seconds:.6g},order={self.order}"
        if self.method == "savgol":
            return f"savgol:window={self.window},order={self.order}"
        if self.method == "spline" and self.lam is not None:
            return f"spline:lam={self.lam:.6g}"
        return self.method

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return {
            "method": self.method,
            "window": self.window,
            "order": self.order,
            "lam": self.lam,
            "seconds": self.seconds,
        }

    def in_seconds(self, dt: float | None) -> DerivativeSettings:
        """These settings with a savgol window of samples spaced ``dt`` given in seconds.

        Other settings (and ``dt`` None) are returned unchanged.
        """
        if self.method != "savgol" or self.window is None or dt is None:
            return self
        return DerivativeSettings("savgol", order=self.order, seconds=self.window * dt)

    def samples(self, dt: float) -> int:
        """The savgol window in samples spaced ``dt``: ``window``, or the odd count nearest to
        ``seconds / dt``."""
        if self.window is not None:
            return self.window
        return int(round(self.seconds / dt)) // 2 * 2 + 1  # type: ignore[operator]

    @classmethod
    def from_dict(cls, d: dict) -> DerivativeSettings:
        """The settings of :meth:`to_dict` (other keys of ``d``, e.g. those of a recorded
        choice, are ignored)."""
        return cls(d["method"], d["window"], d["order"], d["lam"], d.get("seconds"))


def parse_derivatives(text: str) -> DerivativeSettings:
    """Read ``METHOD[:key=value,...]`` (module docstring).

    Raises:
        ValueError: naming the bad part and what is expected.
    """
    method, kwargs = parse_option_text(
        text, "derivatives", {"window": int, "order": int, "lam": float, "seconds": float}
    )
    return DerivativeSettings(method=method, **kwargs)  # type: ignore[arg-type]


def sampling_interval(t: np.ndarray) -> float | None:
    """The sampling interval of uniformly sampled times, or None if the sampling is irregular.

    Uniform means every interval is within :data:`SAMPLING_TOLERANCE` of the median interval.
    """
    steps = np.diff(np.asarray(t, dtype=np.float64))
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > SAMPLING_TOLERANCE * dt:
        return None
    return float((t[-1] - t[0]) / (len(t) - 1))


def _irregular_message(t: np.ndarray) -> str:
    steps = np.diff(t)
    dt = float(np.median(steps))
    worst = int(np.argmax(np.abs(steps - dt)))
    return (
        f"Savitzky-Golay needs uniform sampling; the interval after row {worst} is "
        f"{steps[worst]:.6g} s against a median of {dt:.6g} s (tolerance "
        f"{SAMPLING_TOLERANCE:g} of it): use --derivatives spline, or resample the log"
    )


def savgol_coefficients(window: int, order: int, deriv: int, delta: float) -> np.ndarray:
    """Savitzky-Golay correlation coefficients of the centre sample, shape ``(window,)``.

    ``sum_j c_j x[n + j - window // 2]`` is the ``deriv``-th derivative at sample ``n`` of the
    degree-``order`` least-squares polynomial through the window (sample spacing ``delta``).
    Computed on the abscissa scaled to [-1, 1] (module docstring).
    """
    half = window // 2
    u = np.arange(-half, half + 1) / half
    vandermonde = np.vander(u, order + 1, increasing=True)
    pinv = np.linalg.pinv(vandermonde)  # row k: coefficient of u^k
    return pinv[deriv] * math.factorial(deriv) / (half * delta) ** deriv


@dataclass(frozen=True)
class SmoothedSignal:
    """A smoothed signal and its derivatives on the kept samples.

    Attributes:
        keep: ``(N,)`` bool, the samples with an estimate (the ends are dropped).
        values: ``(max_order + 1, n_kept, C)``: derivative ``k`` of each of ``C`` channels.
    """

    keep: np.ndarray
    values: np.ndarray


def smooth_signal(
    t: np.ndarray, x: np.ndarray, settings: DerivativeSettings, max_order: int = 2
) -> SmoothedSignal:
    """Smooth ``x`` and estimate its derivatives up to ``max_order``.

    Args:
        t: ``(N,)`` strictly increasing times [s].
        x: ``(N, C)`` samples of ``C`` channels.
        settings: a ``"savgol"`` or ``"spline"`` setting (``"auto"`` is resolved by
            :mod:`problems.quadrotor.derivative_choice`).
        max_order: highest derivative (``<= order`` for savgol; ``<= 2`` for the cubic spline).

    Raises:
        ValueError: ``"auto"`` settings, irregular sampling with savgol (the message names the
            interval), or too few samples for the window.
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise ValueError(f"x must have shape ({t.shape[0]}, C); got {x.shape}")
    n = t.shape[0]
    if settings.method == "savgol":
        if not max_order <= settings.order:  # type: ignore[operator]
            raise ValueError(f"savgol order {settings.order} cannot give derivative {max_order}")
        dt = sampling_interval(t)
        if dt is None:
            raise ValueError(_irregular_message(t))
        window = settings.samples(dt)
        if window <= settings.order:  # type: ignore[operator]
            raise ValueError(
                f"savgol window of {settings.seconds:g} s is {window} sample(s) at "
                f"dt = {dt:.6g} s; more than order {settings.order} are needed"
            )
        half = window // 2
        if n < window + 1:
            raise ValueError(
                f"savgol window {window} needs more than {window} samples; the data have {n}"
            )
        keep = np.zeros(n, dtype=bool)
        keep[half : n - half] = True
        values = np.empty((max_order + 1, int(keep.sum()), x.shape[1]))
        for k in range(max_order + 1):
            c = savgol_coefficients(window, settings.order, k, dt)  # type: ignore[arg-type]
            values[k] = scipy.ndimage.correlate1d(x, c, axis=0, mode="nearest")[keep]
        return SmoothedSignal(keep, values)
    if settings.method == "spline":
        if max_order > 2:
            raise ValueError(f"the cubic smoothing spline cannot give derivative {max_order}")
        edge = max(1, int(math.ceil(SPLINE_EDGE_FRACTION * n)))
        keep = np.zeros(n, dtype=bool)
        keep[edge : n - edge] = True
        values = np.empty((max_order + 1, int(keep.sum()), x.shape[1]))
        for ch in range(x.shape[1]):
            spline = scipy.interpolate.make_smoothing_spline(t, x[:, ch], lam=settings.lam)
            for k in range(max_order + 1):
                values[k, :, ch] = (spline.derivative(k) if k else spline)(t[keep])
        return SmoothedSignal(keep, values)
    raise ValueError(
        f"derivative method {settings.method!r} must be resolved to savgol or spline first"
    )


def candidate_settings(n_samples: int, dt: float | None) -> list[DerivativeSettings]:
    """The settings ``"auto"`` chooses from, for ``n_samples`` samples spaced ``dt`` (None =
    irregular: smoothing splines only).

    Savitzky-Golay windows of 0.1 to 1.6 s (odd sample counts, at most a fifth of the flight)
    with orders 3, 5, 7 and 9, and the smoothing spline with its GCV strength.
    """
    out: list[DerivativeSettings] = []
    if dt is not None:
        for seconds in (0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6):
            window = int(round(seconds / dt)) // 2 * 2 + 1
            for order in (3, 5, 7, 9):
                if order < window and window <= n_samples // 5:
                    setting = DerivativeSettings("savgol", window=window, order=order)
                    if setting not in out:
                        out.append(setting)
    out.append(DerivativeSettings("spline"))
    return out


def difference_noise_std(x: np.ndarray, order: int = 4) -> np.ndarray:
    """White-noise standard deviation of each channel of a densely sampled smooth signal.

    The ``order``-th difference of white noise of variance ``s^2`` has variance
    ``binom(2 order, order) s^2``, while that of a smooth signal sampled much faster than it
    varies is negligible; a median absolute deviation makes the estimate robust to the motion's
    few sharp samples. Coarse sampling makes it an upper bound.

    Args:
        x: ``(N, C)`` samples.

    Returns:
        ``(C,)`` estimated noise standard deviations.
    """
    d = np.diff(np.asarray(x, dtype=np.float64), n=order, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return 1.4826 * mad / math.sqrt(math.comb(2 * order, order))
