"""The flights a vehicle is meant to fly: a seeded distribution of multisines and manoeuvres.

Issue 27's test-flight distribution, fixed here before any design was compared on it. It
belongs to the benchmark (``benchmarks.bench_excitation --distribution``): the test flights
(:data:`TEST_SEED`) are never used to design or tune anything. A draw of
:func:`draw_flights` is a list of :class:`Flight` records, every one flown by the vehicle at
every sample (:mod:`problems.excitation.flyability`) and within the *allowed envelope* (the
design's default :class:`~problems.excitation.design.ExcitationLimits`: |phi|, |theta| <=
0.5 rad, |dphi|, |dtheta|, |dpsi| <= 2 rad/s; the heading psi itself is free), each 10 s or
less at dt = 0.02 s. Flight ``i`` is drawn from its own stream
``numpy.random.default_rng([seed, i])``, so a draw of ``n`` flights is the first ``n`` of any
longer draw. Two kinds alternate, multisine first (``i`` even):

* **multisine** (``i`` even): per angle 2-4 terms (uniform), frequencies uniform in
  ``[0.1, f_top]`` Hz with ``f_top`` uniform in [0.3, 1] (the design's band is 0.1-1 Hz; a
  slower flight reaches larger angles within the rotors' authority), phases uniform in
  [0, 2 pi), relative amplitudes uniform in [0.2, 1] (psi's times a factor uniform in
  [0, 0.5]: the rotors' yaw authority is the smallest), 10 s; the whole flight
  then scaled by ``u`` times the largest factor that is flyable and within the envelope
  (:func:`~problems.excitation.scaling.flyable_motion_scale`), ``u`` uniform in [0.4, 1], so
  the flights spread from gentle to as aggressive as the vehicle allows;
* **manoeuvre** (``i`` odd): a flat-output flight (position and heading on a smooth profile,
  attitude by differential flatness), the paper's crackle profile or the rest-to-rest profile
  (equally likely), a horizontal displacement of uniform direction and length uniform in
  [0.5, 8] m, no vertical one (the flyability check assumes altitude hold), a heading change
  uniform in [-pi, pi], a duration uniform in [3, 10] s (rounded to dt). A draw outside the
  envelope or not flown at every sample is redrawn from the same stream (at most
  :data:`MAX_DRAWS` times).

These are the flights a model identified from any training flight must predict; the relative
RMS torque error over each one is what ``bench_excitation`` compares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits
from problems.excitation.flyability import flyability
from problems.excitation.scaling import flyable_motion_scale
from problems.quadrotor.physics import (
    COLUMNS,
    ExcitationTrajectory,
    FlatOutputTrajectory,
    inverse_dynamics,
    make_trajectory,
    sample_times,
)

__all__ = [
    "TEST_SEED",
    "DESIGN_SEED",
    "N_TEST_FLIGHTS",
    "MAX_DRAWS",
    "Flight",
    "draw_flights",
    "design_representatives",
    "motion_dataset",
    "within_envelope",
]

#: The seed of the test flights (fixed in code before any comparison; never design with it).
TEST_SEED = 27_2027
#: A disjoint seed for flights a design criterion may use as its representative set.
DESIGN_SEED = 27_1015
#: How many test flights the benchmark draws.
N_TEST_FLIGHTS = 20
#: How many representative flights a design criterion draws (with :data:`DESIGN_SEED`), and
#: the sample step they are thinned by (0.16 s at dt 0.02 s: six samples per period at 1 Hz;
#: the criterion sums squared errors over samples, the thinning only makes it cheaper).
N_DESIGN_FLIGHTS = 8
DESIGN_STEP = 8
#: Draws of one manoeuvre before giving up.
MAX_DRAWS = 200
#: The multisines' band [Hz] (the design's) and duration [s].
BAND = (0.1, 1.0)
MULTISINE_DURATION = 10.0
#: The grid of the multisines' largest factor (of the unit-amplitude shape).
SCALE_STEP = 0.001


@dataclass(frozen=True)
class Flight:
    """One flight of the distribution.

    Attributes:
        name: ``"<kind>-<index>"``.
        kind: ``"multisine"`` or ``"manoeuvre"``.
        t: ``(N,)`` sample times [s].
        q, dq, ddq: ``(N, 3)`` the attitude, its rates and accelerations.
        description: how it was drawn (JSON-able).
    """

    name: str
    kind: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    description: dict

    def dataset(self, vehicle: Vehicle) -> pd.DataFrame:
        """The flight as a data set with ``vehicle``'s exact torques."""
        return motion_dataset(self.t, self.q, self.dq, self.ddq, vehicle, self.description)


def motion_dataset(
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    vehicle: Vehicle,
    description: dict | None = None,
) -> pd.DataFrame:
    """A data set (the columns of ``experiments.simulate``) of a sampled motion, with the rigid
    body's exact torques; ``description`` goes to ``attrs["flight"]``."""
    tau = inverse_dynamics(q, dq, ddq, vehicle.params)
    df = pd.DataFrame(np.column_stack([t, q, dq, ddq, tau]), columns=list(COLUMNS))
    df.attrs["flight"] = dict(description or {})
    return df


def within_envelope(
    q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, vehicle: Vehicle, limits: ExcitationLimits
) -> bool:
    """Whether ``vehicle`` flies ``(q, dq, ddq)`` at every sample with |phi|, |theta| and every
    rate within ``limits`` (psi itself is free)."""
    if np.abs(q[:, :2]).max() > limits.max_angle:
        return False
    if np.any(np.abs(dq).max(axis=0) > limits.rate_limits):
        return False
    rotors = flyability(q, dq, ddq, vehicle.params, vehicle.mixer, vehicle.max_rotor_speed)
    return bool(rotors.feasible.all())


def _multisine(rng: np.random.Generator, vehicle, limits, dt: float) -> tuple:
    terms = int(rng.integers(2, 5))
    top_frequency = rng.uniform(0.3, BAND[1])
    frequencies = rng.uniform(BAND[0], top_frequency, size=(3, terms))
    phases = rng.uniform(0.0, 2.0 * math.pi, size=(3, terms))
    amplitudes = rng.uniform(0.2, 1.0, size=(3, terms))
    amplitudes[2] *= rng.uniform(0.0, 0.5)
    u = float(rng.uniform(0.4, 1.0))
    shape = ExcitationTrajectory(
        duration=MULTISINE_DURATION,
        amplitudes=tuple(map(tuple, amplitudes.tolist())),
        frequencies=tuple(map(tuple, frequencies.tolist())),
        phases=tuple(map(tuple, phases.tolist())),
    )
    t = sample_times(MULTISINE_DURATION, dt)
    q, dq, ddq = shape.angles(t)
    top = flyable_motion_scale(
        q, dq, ddq, vehicle, limits.max_angle, limits.rate_limits, step=SCALE_STEP, max_scale=10.0
    )
    s = u * top
    description = {
        "amplitudes": (s * amplitudes).tolist(),
        "frequencies": frequencies.tolist(),
        "phases": phases.tolist(),
        "fraction_of_largest": u,
        "largest_factor": top,
    }
    return t, s * q, s * dq, s * ddq, description


def _manoeuvre(rng: np.random.Generator, vehicle, limits, dt: float) -> tuple:
    for _ in range(MAX_DRAWS):
        profile = "paper" if rng.uniform() < 0.5 else "rest-to-rest"
        direction = rng.uniform(0.0, 2.0 * math.pi)
        length = rng.uniform(0.5, 8.0)
        yaw = rng.uniform(-math.pi, math.pi)
        duration = round(round(rng.uniform(3.0, 10.0) / dt) * dt, 9)
        displacement = (length * math.cos(direction), length * math.sin(direction), 0.0)
        t = sample_times(duration, dt)
        # the registered flight's profile on this path (the paper's factory takes no path)
        trajectory = FlatOutputTrajectory(
            make_trajectory(profile, duration).profile, displacement, yaw
        )
        q, dq, ddq = trajectory.angles(t, vehicle.params.gravity)
        if within_envelope(q, dq, ddq, vehicle, limits):
            description = {
                "profile": profile,
                "displacement": list(displacement),
                "yaw_displacement": yaw,
                "duration": duration,
            }
            return t, q, dq, ddq, description
    raise ValueError(f"no flyable manoeuvre in {MAX_DRAWS} draws: are the limits too tight?")


def draw_flights(
    n: int,
    seed: int,
    vehicle: Vehicle | None = None,
    limits: ExcitationLimits | None = None,
    dt: float = 0.02,
) -> list[Flight]:
    """``n`` flights of the distribution (module docstring), flight ``i`` from
    ``default_rng([seed, i])``.

    Args:
        n: how many (>= 1).
        seed: :data:`TEST_SEED` for the benchmark's test flights, another for anything else.
        vehicle: what flies them (default: inertias 0.5 / 0.7 / 0.9 kg m^2, the default mixer,
            the benchmark's vehicle).
        limits: the envelope (default :class:`ExcitationLimits`'s).
        dt: sample spacing [s].
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer >= 1; got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    from problems.quadrotor.physics import QuadrotorParams

    vehicle = vehicle or Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    limits = limits or ExcitationLimits()
    flights = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        kind = "multisine" if i % 2 == 0 else "manoeuvre"
        draw = _multisine if kind == "multisine" else _manoeuvre
        t, q, dq, ddq, description = draw(rng, vehicle, limits, dt)
        description = {"kind": kind, "seed": [seed, i], **description}
        flights.append(Flight(f"{kind}-{i}", kind, t, q, dq, ddq, description))
    return flights


def design_representatives(
    n: int = N_DESIGN_FLIGHTS,
    step: int = DESIGN_STEP,
    vehicle: Vehicle | None = None,
    limits: ExcitationLimits | None = None,
):
    """The prediction criterion's representative flights
    (:class:`~problems.excitation.prediction.RepresentativeFlights`): ``n`` flights drawn with
    :data:`DESIGN_SEED` (never the test flights' seed), every ``step``-th sample."""
    from problems.excitation.prediction import RepresentativeFlights

    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise ValueError(f"step must be an integer >= 1; got {step!r}")
    flights = draw_flights(n, DESIGN_SEED, vehicle, limits)
    return RepresentativeFlights.from_arrays(
        {f.name: (f.q[::step], f.dq[::step], f.ddq[::step]) for f in flights}
    )
