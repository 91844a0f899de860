"""Identification cases with separate training and test data (issue 9, item 4).

A case is a simulated flight (trajectory, physical parameters, sample spacing) with a training
window and a test window. The test data are either a later window of the same flight or, for
the paper's flat trajectory (a single 3 s curve), a different flight of the same manoeuvre.
Noise, when a case has it, is added to the *training* torques only: the test torques are exact,
so a test error measures the model and not the noise. Test windows are chosen to lie inside the
training window's (phi, theta) range (a model is not asked to extrapolate); where a few test
samples fall slightly outside, the case's description says by how much
(:func:`range_coverage` measures it).

The registry :data:`CASES` spans rigid bodies of four inertia sets (the paper's equal 0.6 kg m^2; the unequal
0.5 / 0.7 / 0.9 of issue 9; a small axisymmetric airframe, 0.0082 / 0.0082 / 0.0149 kg m^2,
whose torques are about 70 times smaller, so nothing may depend on absolute torque levels;
the unequal set with products of inertia) and two vehicles that are no rigid body (issue 29:
a world-levelled camera gimbal and a battery on a sprung rail,
:mod:`problems.quadrotor.physics.payloads`, where the rigid-body white-box is biased),
three excitation kinds (the paper's flat trajectory, the default sum-of-sines attitude
excitation with |phi|, |theta| <= 0.5 rad, and a wider sum of sines reaching 0.75 rad)
and noise-free and noisy (1 % of the torque RMS) training torques. Each sum-of-sines or paper training set has 301 or 401
samples (the products-of-inertia flight's 4001), so that one chromosome evaluation with refinement stays well under 0.1 s. The
``*-angles`` cases are flight logs (issue 13): 200 Hz, noisy angles and torques only
(:meth:`IdentificationCase.training_log`); their derivatives are estimated and the data decimated
after differentiation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from evo.messages import shown
from problems.quadrotor.physics.data import TORQUE_COLUMNS, simulate_dataset
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.physics.trajectory import make_trajectory, sample_times

__all__ = [
    "Flight",
    "IdentificationCase",
    "RangeCoverage",
    "range_coverage",
    "CASES",
    "get_case",
]


@dataclass(frozen=True)
class Flight:
    """One simulated flight: a registered trajectory, its duration and its options.

    Args:
        trajectory: a name in :data:`problems.quadrotor.physics.trajectory.TRAJECTORIES`.
        duration: T [s], samples at ``t = 0, dt, ..., T``.
        options: keyword arguments of the trajectory factory (e.g. ``amplitudes``).
    """

    trajectory: str
    duration: float
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))
        try:  # the trajectory's own validation: name, options, duration
            make_trajectory(self.trajectory, self.duration, **self.options)
        except ValueError as exc:
            raise ValueError(f"Flight: {exc}") from None
        object.__setattr__(self, "duration", float(self.duration))

    def simulate(
        self,
        dt: float,
        params: QuadrotorParams,
        noise: float = 0.0,
        seed: int | None = None,
    ) -> pd.DataFrame:
        """The flight's data set (see :func:`problems.quadrotor.physics.data.simulate_dataset`)."""
        return simulate_dataset(
            self.trajectory,
            dt=dt,
            duration=self.duration,
            params=params,
            noise=noise,
            seed=seed,
            **dict(self.options),
        )


def _window(name: str, value: object, duration: float) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a pair (t0, t1) of times in s; got {shown(value)}"
        ) from None
    if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 < t1 <= duration):
        raise ValueError(
            f"{name} must satisfy 0 <= t0 < t1 <= {duration} (the flight's duration); got {shown(value)}"
        )
    return t0, t1


def _rows(df: pd.DataFrame, window: tuple[float, float], dt: float) -> pd.DataFrame:
    """Rows with ``t0 <= t <= t1`` (to a rounding tolerance), re-indexed from 0."""
    t = df["t"].to_numpy()
    tol = 1e-9 * dt
    keep = (t >= window[0] - tol) & (t <= window[1] + tol)
    out = df.loc[keep].reset_index(drop=True)
    out.attrs = dict(df.attrs)
    return out


@dataclass(frozen=True)
class IdentificationCase:
    """A simulated identification problem with separate training and test data.

    Args:
        name: registry name, e.g. ``"unequal-sines-noisy"``.
        description: what the case tests, and any extrapolation of its test data.
        params: the true physical parameters.
        flight: the flight the training window is cut from.
        dt: sample spacing [s].
        train_window: ``(t0, t1)`` [s] of ``flight``, inclusive.
        test_window: ``(t0, t1)`` [s], inclusive, of ``test_flight`` (or of ``flight`` when
            ``test_flight`` is None, and then disjoint from ``train_window``).
        test_flight: a different flight for the test data; None = the same flight.
        noise: standard deviation of the Gaussian noise added to the training torques, as a
            fraction of the RMS of the noise-free training torques (all three components).
        seed: seed of that noise.
        angle_noise: standard deviation [rad] of the attitude noise of the training *log*
            (:meth:`training_log`): a case with it is identified from noisy angles and noisy
            torques only, its derivatives estimated (:mod:`problems.quadrotor.derivative_choice`).
    """

    name: str
    description: str
    params: QuadrotorParams
    flight: Flight
    dt: float
    train_window: tuple[float, float]
    test_window: tuple[float, float]
    test_flight: Flight | None = None
    noise: float = 0.0
    seed: int = 0
    angle_noise: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(
                f"IdentificationCase.name must be a non-empty string; got {self.name!r}"
            )
        if not isinstance(self.params, QuadrotorParams):
            raise ValueError(
                f"IdentificationCase.params must be a QuadrotorParams; got "
                f"{type(self.params).__name__}"
            )
        for attr in ("flight", "test_flight"):
            value = getattr(self, attr)
            if not (isinstance(value, Flight) or (attr == "test_flight" and value is None)):
                raise ValueError(
                    f"IdentificationCase.{attr} must be a Flight; got {type(value).__name__}"
                )
        try:
            sample_times(self.flight.duration, self.dt)
        except ValueError as exc:
            raise ValueError(f"IdentificationCase: {exc}") from None
        object.__setattr__(self, "dt", float(self.dt))
        train = _window("IdentificationCase.train_window", self.train_window, self.flight.duration)
        test_duration = (self.test_flight or self.flight).duration
        test = _window("IdentificationCase.test_window", self.test_window, test_duration)
        if self.test_flight is None and not (train[1] < test[0] or test[1] < train[0]):
            raise ValueError(
                f"IdentificationCase.test_window {test} overlaps train_window {train} of the "
                "same flight; the windows must be disjoint"
            )
        object.__setattr__(self, "train_window", train)
        object.__setattr__(self, "test_window", test)
        if isinstance(self.noise, bool) or not isinstance(
            self.noise, int | float | np.integer | np.floating
        ):
            raise ValueError(
                f"IdentificationCase.noise must be a non-negative fraction; got {shown(self.noise)}"
            )
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(
                f"IdentificationCase.noise must be a non-negative fraction; got {shown(self.noise)}"
            )
        object.__setattr__(self, "noise", float(self.noise))
        if not (
            isinstance(self.angle_noise, int | float)
            and math.isfinite(self.angle_noise)
            and self.angle_noise >= 0
        ):
            raise ValueError(
                f"IdentificationCase.angle_noise must be a non-negative number [rad]; got "
                f"{self.angle_noise!r}"
            )
        object.__setattr__(self, "angle_noise", float(self.angle_noise))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(
                f"IdentificationCase.seed must be a non-negative int; got {self.seed!r}"
            )

    def datasets(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        """Simulate the case: ``(train_df, test_df)``.

        The training torques carry the case's noise (std ``noise`` times the RMS of the exact
        training torques, drawn from ``seed``); the test torques are exact. Each table keeps
        ``attrs["simulation"]`` from :func:`~problems.quadrotor.physics.data.simulate_dataset` and gets
        ``attrs["case"]`` (name, part, window, noise std).
        """
        exact = self.flight.simulate(self.dt, self.params)
        train = _rows(exact, self.train_window, self.dt)
        noise_std = 0.0
        if self.noise > 0:
            rms = float(np.sqrt(np.mean(train[list(TORQUE_COLUMNS)].to_numpy() ** 2)))
            noise_std = self.noise * rms
            noisy = self.flight.simulate(self.dt, self.params, noise=noise_std, seed=self.seed)
            train = _rows(noisy, self.train_window, self.dt)
        if self.test_flight is None:
            test = _rows(exact, self.test_window, self.dt)
        else:
            test = _rows(self.test_flight.simulate(self.dt, self.params), self.test_window, self.dt)
        for part, df, window, std in (
            ("train", train, self.train_window, noise_std),
            ("test", test, self.test_window, 0.0),
        ):
            df.attrs["case"] = {
                "name": self.name,
                "part": part,
                "window": list(window),
                "torque_noise_std": std,
            }
        return train, test

    @property
    def log_form(self) -> bool:
        """Whether the case is identified from a log with noisy angles (no derivatives)."""
        return self.angle_noise > 0

    def training_log(self) -> pd.DataFrame:
        """The training data as a flight log: ``t``, the angles with ``angle_noise`` and the
        noisy torques (:func:`problems.quadrotor.physics.flightlog.to_log_form`, seeded by ``seed``)."""
        from problems.quadrotor.physics.flightlog import to_log_form

        train, _ = self.datasets()
        return to_log_form(train, angle_noise=self.angle_noise, seed=self.seed)


@dataclass(frozen=True)
class RangeCoverage:
    """How well the training data cover the test data in the (phi, theta) plane.

    Attributes:
        fraction_outside: fraction of test samples with phi or theta outside the training range.
        max_excess: largest distance outside the range, as a fraction of that coordinate's
            training range (0 when every test sample is inside).
        max_distance: largest distance from a test sample to its nearest training sample, in
            coordinates normalised by the training range (0 when every test point is a training
            point): how far off the training support the test data go.
    """

    fraction_outside: float
    max_excess: float
    max_distance: float

    def to_dict(self) -> dict[str, float]:
        """JSON-able fields."""
        return {
            "fraction_outside": self.fraction_outside,
            "max_excess": self.max_excess,
            "max_distance": self.max_distance,
        }


def range_coverage(train: pd.DataFrame, test: pd.DataFrame) -> RangeCoverage:
    """Measure how far ``test`` leaves the (phi, theta) range and support of ``train``."""
    angles = ["phi", "theta"]
    x_train, x_test = train[angles].to_numpy(), test[angles].to_numpy()
    lo, hi = x_train.min(axis=0), x_train.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    excess = np.maximum(np.maximum(lo - x_test, x_test - hi), 0.0) / span
    distance, _ = cKDTree((x_train - lo) / span).query((x_test - lo) / span, k=1)
    return RangeCoverage(
        fraction_outside=float(np.mean(np.any(excess > 0, axis=1))),
        max_excess=float(excess.max(initial=0.0)),
        max_distance=float(distance.max(initial=0.0)),
    )


# --------------------------------------------------------------------------------------------
# the registry
# --------------------------------------------------------------------------------------------

PAPER_PARAMS = QuadrotorParams()
UNEQUAL_PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
SMALL_PARAMS = QuadrotorParams(mass=1.0, Ix=0.0082, Iy=0.0082, Iz=0.0149)

#: The default sum-of-sines attitude excitation (|phi|, |theta| <= 0.5 rad), 27 s. Its
#: frequencies are odd multiples of 0.01 Hz, so it is symmetric in time about t = 25 s (the
#: angles at 25 + s equal those at 25 - s, the rates are reversed and the torques identical):
#: a test window must not mirror the training window, which (17, 27) against (0, 16) does not.
SINES = Flight("excitation", 27.0)
#: A wider sum of sines (|phi|, |theta| <= 0.75 rad, cos(theta) down to 0.73), 27 s, on
#: frequencies off the 0.01 Hz grid (no time symmetry).
WIDE_SINES = Flight(
    "excitation",
    27.0,
    {
        "amplitudes": ((0.5, 0.25), (0.5, 0.25), (1.5, 0.5)),
        "frequencies": ((0.331, 0.787), (0.443, 1.009), (0.127, 0.452)),
    },
)
#: The products-of-inertia flight (issue 24): a sum of sines with |phi|, |theta| <= 0.5 rad on
#: frequencies off the 0.01 Hz grid (no time symmetry over its 52 s), sampled at 100 Hz.
PRODUCTS_SINES = Flight(
    "excitation",
    52.0,
    {
        "amplitudes": ((0.3, 0.2), (0.3, 0.2), (1.5, 0.5)),
        "frequencies": ((0.331, 0.787), (0.443, 1.009), (0.127, 0.452)),
    },
)
#: An airframe with products of inertia (an offset gimbal or battery): unequal moments with
#: off-diagonal entries of 4-8 % of the diagonal, so every entry of J(q) varies, J12 and J13
#: included (J12 = Ixy cos(phi) - Ixz sin(phi)).
PRODUCTS_PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, Ixy=0.02, Ixz=-0.04, Iyz=0.035)
#: A world-levelled camera gimbal (issue 29) on the unequal airframe: its payload's vertical
#: moment 0.12 kg m^2 turns with yaw only, adding 0.12 e3 e3^T to J(q) in Euler-rate
#: coordinates (:mod:`problems.quadrotor.physics.payloads`): no constant body tensor gives it.
GIMBAL_PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, gimbal_Iz=0.12)
#: A 1 kg battery on a sprung rail along body x, 0.25 m below the pivot, displaced
#: 0.3 sin(theta) m by gravity (issue 29; :mod:`problems.quadrotor.physics.payloads`).
SLIDER_PARAMS = QuadrotorParams(
    Ix=0.5, Iy=0.7, Iz=0.9, slider_mass=1.0, slider_x0=0.0, slider_z=-0.25, slider_travel=0.3
)
SINES_DT = 0.04
LOG_DT = 0.005  # 200 Hz, a flight controller's logging rate
TRAIN_WINDOW = (0.0, 16.0)  # 401 samples at dt = 0.04
TEST_WINDOW = (17.0, 27.0)  # 251 samples, 1 s after the training window

_SINES_COVERAGE = (
    "Test samples lie within 0.09 (normalised) of a training sample; 0.4 % of them are "
    "outside the training range, by at most 0.1 % of it."
)
_PRODUCTS_COVERAGE = (
    "Test samples lie within 0.08 (normalised) of a training sample; 0.1 % of them are "
    "outside the training range, by at most 0.01 % of it."
)
_WIDE_COVERAGE = (
    "Test samples lie within 0.08 (normalised) of a training sample; 1.6 % of them are outside "
    "the training range, by at most 0.9 % of it (slight extrapolation)."
)


def _sines_case(
    name: str,
    description: str,
    params: QuadrotorParams,
    flight: Flight,
    noise: float = 0.0,
    seed: int = 0,
) -> IdentificationCase:
    """A sum-of-sines case: dt = 0.04 s, train on 0-16 s, test on 17-27 s."""
    coverage = _WIDE_COVERAGE if flight is WIDE_SINES else _SINES_COVERAGE
    return IdentificationCase(
        name=name,
        description=f"{description} {coverage}",
        params=params,
        flight=flight,
        dt=SINES_DT,
        train_window=TRAIN_WINDOW,
        test_window=TEST_WINDOW,
        noise=noise,
        seed=seed,
    )


def _products_flight_case(
    name: str, description: str, params: QuadrotorParams, seed: int
) -> IdentificationCase:
    """A case on ``products-sines-noisy``'s flight and windows: 100 Hz, train on 0-40 s
    (4001 samples) with 1 % torque noise, test on 41-51 s (1001 samples)."""
    return IdentificationCase(
        name=name,
        description=(
            f"{description} A sum of sines off the 0.01 Hz grid, 100 Hz, train on 0-40 s "
            "(4001 samples) with 1 % torque noise, test on 41-51 s (1001 samples). "
            + _PRODUCTS_COVERAGE
        ),
        params=params,
        flight=PRODUCTS_SINES,
        dt=0.01,
        train_window=(0.0, 40.0),
        test_window=(41.0, 51.0),
        noise=0.01,
        seed=seed,
    )


_CASES = (
    IdentificationCase(
        name="paper-flat",
        description=(
            "The paper's protocol: equal inertias, the paper's flat trajectory (3 s, dt = 0.01, "
            "301 samples). Test: the same manoeuvre flown 10 % slower (3.3 s, 331 samples), a "
            "different flight whose (phi, theta) curve lies inside the training range, within "
            "0.08 (normalised) of the training curve."
        ),
        params=PAPER_PARAMS,
        flight=Flight("paper", 3.0),
        dt=0.01,
        train_window=(0.0, 3.0),
        test_flight=Flight("paper", 3.3),
        test_window=(0.0, 3.3),
    ),
    _sines_case(
        "paper-sines",
        "Equal inertias (only D13 varies) under the default sum-of-sines excitation.",
        PAPER_PARAMS,
        SINES,
    ),
    _sines_case(
        "unequal-sines",
        "Issue 9's symptom: Ix, Iy, Iz = 0.5, 0.7, 0.9, default sum-of-sines excitation, "
        "train on an early window, test on a later one.",
        UNEQUAL_PARAMS,
        SINES,
    ),
    _sines_case(
        "unequal-sines-noisy",
        "unequal-sines with Gaussian noise of 1 % of the torque RMS on the training torques.",
        UNEQUAL_PARAMS,
        SINES,
        noise=0.01,
        seed=9,
    ),
    _sines_case(
        "unequal-wide",
        "Ix, Iy, Iz = 0.5, 0.7, 0.9 under the wider sum of sines (|phi|, |theta| up to 0.75 rad).",
        UNEQUAL_PARAMS,
        WIDE_SINES,
    ),
    _sines_case(
        "small-sines-noisy",
        "A small axisymmetric airframe (Ix = Iy = 0.0082, Iz = 0.0149 kg m^2; torques about 70 "
        "times smaller than the paper's), default sum of sines, 1 % torque noise.",
        SMALL_PARAMS,
        SINES,
        noise=0.01,
        seed=10,
    ),
    _sines_case(
        "small-wide", "The small airframe under the wider sum of sines.", SMALL_PARAMS, WIDE_SINES
    ),
    _products_flight_case(
        "products-sines-noisy",
        "Products of inertia (Ixy, Ixz, Iyz = 0.02, -0.04, 0.035 kg m^2 with Ix, Iy, Iz = "
        "0.5, 0.7, 0.9): every entry of J(q) varies, D12 and D13 with phi and theta.",
        PRODUCTS_PARAMS,
        seed=24,
    ),
    _products_flight_case(
        "gimbal-sines-noisy",
        "Issue 29's world-levelled camera gimbal on the unequal airframe (Ix, Iy, Iz = 0.5, "
        "0.7, 0.9; the payload keeps roll and pitch level and turns with yaw, J = W^T I W + "
        "0.12 e3 e3^T): no rigid body's inertia matrix, so the rigid-body white-box is biased.",
        GIMBAL_PARAMS,
        seed=29,
    ),
    _products_flight_case(
        "slider-sines-noisy",
        "Issue 29's payload that shifts with attitude: a 1 kg battery on a sprung rail along "
        "body x, 0.25 m below the pivot, at x = 0.3 sin(theta) m (J = W^T I W + m B^T B, "
        "B = -[r]_x W + 0.3 cos(theta) e1 e2^T), on the unequal airframe.",
        SLIDER_PARAMS,
        seed=30,
    ),
    IdentificationCase(
        name="unequal-sines-angles",
        description=(
            "Issue 13's flight log: unequal-sines sampled at 200 Hz (dt = 0.005), identified from "
            "the angles with 1 mrad noise and the torques with 1 % noise only; rates and "
            "accelerations are estimated (training_log). Test window exact. " + _SINES_COVERAGE
        ),
        params=UNEQUAL_PARAMS,
        flight=SINES,
        dt=LOG_DT,
        train_window=TRAIN_WINDOW,
        test_window=TEST_WINDOW,
        noise=0.01,
        seed=13,
        angle_noise=1e-3,
    ),
    IdentificationCase(
        name="small-sines-angles",
        description=(
            "The small airframe's flight log at 200 Hz: angles with 1 mrad noise, torques with "
            "1 % noise, derivatives estimated. " + _SINES_COVERAGE
        ),
        params=SMALL_PARAMS,
        flight=SINES,
        dt=LOG_DT,
        train_window=TRAIN_WINDOW,
        test_window=TEST_WINDOW,
        noise=0.01,
        seed=14,
        angle_noise=1e-3,
    ),
)

#: The identification cases by name, in a fixed order.
CASES: dict[str, IdentificationCase] = {case.name: case for case in _CASES}


def get_case(name: str) -> IdentificationCase:
    """The registered case ``name``.

    Raises:
        ValueError: unknown name (the message lists the valid ones).
    """
    if name not in CASES:
        raise ValueError(f"unknown identification case {name!r}; valid: {', '.join(CASES)}")
    return CASES[name]
