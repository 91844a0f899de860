"""Flight logs: what a real log holds, turned into an identification data set (issue 13, item 1).

A *log-form* table has a time column ``t`` and:

- attitude, either Z-Y-X Euler angles ``phi, theta, psi`` [rad] or a unit quaternion
  ``qw, qx, qy, qz`` (body to world, scalar first; converted with
  ``scipy.spatial.transform.Rotation`` as the intrinsic ``"ZYX"`` sequence, R = Rz(psi)
  Ry(theta) Rx(phi), the convention of :mod:`problems.quadrotor.physics.model`); psi is unwrapped,
  and implausible logs (degrees, ``t`` not in seconds, gaps, negative rotor speeds, too many
  rows) are refused by :mod:`problems.quadrotor.physics.log_checks`;
- optionally rates, either Euler rates ``dphi, dtheta, dpsi`` [rad/s] or body rates ``p, q, r``
  [rad/s] (a gyro; converted by ``dq = W(q)^-1 w``), and optionally Euler accelerations
  ``ddphi, ddtheta, ddpsi`` [rad/s^2];
- torques, either generalised ``tau_phi, tau_theta, tau_psi`` [N m], body torques
  ``tau_x, tau_y, tau_z`` [N m], or rotor speeds ``w1, w2, w3, w4`` [rad/s], converted through the
  rotor mixer (:class:`Mixer`) to body torques and then to generalised torques
  ``tau = W(q)^T tau_B`` like the simulator's.

Missing derivatives are estimated (:mod:`problems.quadrotor.physics.derivatives`): rates and
accelerations from the angles, or accelerations from the given rates. The samples at the ends
without an estimate are dropped, and the result may be decimated (every ``k``-th sample kept,
*after* differentiation, so the estimate uses every sample) to bound the cost of an evaluation.

:func:`to_log_form` does the reverse for a simulated data set (angle noise, quaternions, body
rates, rotor speeds), so every conversion is tested by a round trip against the simulator.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from evo.messages import shown
from problems.quadrotor.physics.data import (
    ACCELERATION_COLUMNS,
    ANGLE_COLUMNS,
    COLUMNS,
    MIN_ROWS,
    RATE_COLUMNS,
    TORQUE_COLUMNS,
    DatasetError,
    numeric_column,
    validate_dataset,
)
from problems.quadrotor.physics.derivatives import (
    DerivativeSettings,
    sampling_interval,
    smooth_signal,
)
from problems.quadrotor.physics.log_checks import (
    check_log_size,
    check_rotor_speeds,
    check_sampling,
    checked_euler_angles,
)
from problems.quadrotor.physics.model import (
    DEFAULT_ARM_LENGTH,
    QuadrotorParams,
    body_torques,
    euler_rate_matrix,
    generalised_torques,
    mixer_matrix,
)

__all__ = [
    "QUATERNION_COLUMNS",
    "BODY_RATE_COLUMNS",
    "BODY_TORQUE_COLUMNS",
    "ROTOR_COLUMNS",
    "LAYOUTS",
    "QUATERNION_NORM_TOLERANCE",
    "Mixer",
    "LogContent",
    "log_content",
    "is_dataset",
    "euler_to_quaternions",
    "quaternions_to_euler",
    "body_rates",
    "euler_rates",
    "to_log_form",
    "log_times",
    "DerivedLog",
    "derive_log",
    "log_to_dataset",
    "decimation_step",
]

QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
BODY_RATE_COLUMNS = ("p", "q", "r")
BODY_TORQUE_COLUMNS = ("tau_x", "tau_y", "tau_z")
ROTOR_COLUMNS = ("w1", "w2", "w3", "w4")
#: Rotor layouts: ``"plus"`` (rotor 1 on +x_B, 2 on +y_B, 3 on -x_B, 4 on -y_B; the model's) and
#: ``"x"`` (the same turned by +45 degrees about z_B: rotor 1 front-left... at 45, 135, 225, 315
#: degrees). Rotors 1 and 3 turn clockwise seen from above in both.
LAYOUTS = ("plus", "x")
#: Largest | |q| - 1 | accepted for a logged quaternion (it is normalised).
QUATERNION_NORM_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Mixer:
    """The rotor mixer: rotor speeds to body torques.

    Attributes:
        arm_length: l [m], centre of mass to each rotor axis (default
            :data:`~problems.quadrotor.physics.model.DEFAULT_ARM_LENGTH`, 0.25 m, an assumption).
        thrust_factor: k [N s^2], rotor thrust ``k w^2`` (default the paper's 121.5e-6).
        drag_factor: b [N m s^2], rotor reaction torque ``b w^2`` (default the paper's 2.7e-6).
        layout: one of :data:`LAYOUTS` (default ``"plus"``).
    """

    arm_length: float = DEFAULT_ARM_LENGTH
    thrust_factor: float = QuadrotorParams.thrust_factor
    drag_factor: float = QuadrotorParams.drag_factor
    layout: str = "plus"

    def __post_init__(self) -> None:
        for name in ("arm_length", "thrust_factor", "drag_factor"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (
                isinstance(value, int | float) and math.isfinite(value) and value > 0
            ):
                raise ValueError(f"Mixer.{name} must be a positive finite number; got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.layout not in LAYOUTS:
            raise ValueError(
                f"Mixer.layout must be one of {', '.join(LAYOUTS)}; got {self.layout!r}"
            )

    def matrix(self) -> np.ndarray:
        """M ``(4, 4)`` with ``(U, tau_x, tau_y, tau_z) = M (w1^2, ..., w4^2)``."""
        params = QuadrotorParams(thrust_factor=self.thrust_factor, drag_factor=self.drag_factor)
        M = mixer_matrix(params, self.arm_length)
        if self.layout == "x":  # rotor positions turned by +45 deg: so are the roll/pitch torques
            c = s = math.sqrt(0.5)
            M = M.copy()
            M[1:3] = np.array([[c, -s], [s, c]]) @ M[1:3]
        return M

    def body_torques(self, speeds: np.ndarray) -> np.ndarray:
        """Body torques ``(N, 3)`` from rotor speeds ``(N, 4)`` [rad/s]."""
        return (np.asarray(speeds, dtype=np.float64) ** 2 @ self.matrix().T)[:, 1:]

    def rotor_speeds(self, tau_body: np.ndarray, hover_thrust: np.ndarray) -> np.ndarray:
        """Rotor speeds ``(N, 4)`` giving body torques ``(N, 3)``, at a thrust of at least
        ``hover_thrust`` ``(N,)``, raised where needed so that every squared speed is at least a
        tenth of its hover value (the torques do not depend on the thrust)."""
        M = self.matrix()
        inverse = np.linalg.inv(M)
        from_torques = np.asarray(tau_body, dtype=np.float64) @ inverse[:, 1:].T  # (N, 4)
        per_thrust = inverse[:, 0]  # w^2 per newton of thrust, all equal to 1 / (4 k)
        hover = np.asarray(hover_thrust, dtype=np.float64)
        needed = np.max(0.1 * hover[:, None] - from_torques / per_thrust, axis=1)
        thrust = np.maximum(hover, needed)
        squared = thrust[:, None] * per_thrust + from_torques
        return np.sqrt(squared)

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return asdict(self)


# --------------------------------------------------------------------------------------------
# attitude and rate conversions
# --------------------------------------------------------------------------------------------


def euler_to_quaternions(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(N, 4)`` ``(qw, qx, qy, qz)`` of Z-Y-X Euler angles ``(N, 3)``."""
    q = np.asarray(q, dtype=np.float64)
    rotation = Rotation.from_euler("ZYX", q[:, ::-1])  # intrinsic: psi about z, theta, phi
    return rotation.as_quat(scalar_first=True)


def quaternions_to_euler(quaternions: np.ndarray, source: str = "log") -> np.ndarray:
    """Z-Y-X Euler angles ``(N, 3)`` (phi, theta, psi) of quaternions ``(N, 4)``, psi unwrapped.

    Raises:
        DatasetError: a quaternion's norm differs from 1 by more than
            :data:`QUATERNION_NORM_TOLERANCE` (the message names the row).
    """
    quaternions = np.asarray(quaternions, dtype=np.float64)
    norm = np.linalg.norm(quaternions, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE)
    if bad.size:
        raise DatasetError(
            f"{source}: the quaternion (qw, qx, qy, qz) at row {bad[0]} has norm "
            f"{norm[bad[0]]:.6g}; a unit quaternion (norm within {QUATERNION_NORM_TOLERANCE:g} "
            "of 1) is expected"
        )
    angles = Rotation.from_quat(quaternions, scalar_first=True).as_euler("ZYX")[:, ::-1]
    angles[:, 2] = np.unwrap(angles[:, 2])
    return np.ascontiguousarray(angles)


def body_rates(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Body rates ``w = W(q) dq``, ``(N, 3)``."""
    return np.einsum("nij,nj->ni", euler_rate_matrix(q), np.asarray(dq, dtype=np.float64))


def euler_rates(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Euler rates ``dq = W(q)^-1 w``, ``(N, 3)`` (undefined at theta = +-pi/2)."""
    return np.linalg.solve(euler_rate_matrix(q), np.asarray(w, dtype=np.float64)[:, :, None])[
        :, :, 0
    ]


# --------------------------------------------------------------------------------------------
# which columns a log holds
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LogContent:
    """Which kind of each quantity a log-form table holds.

    Attributes:
        attitude: ``"euler"`` or ``"quaternion"``.
        rates: ``"euler"``, ``"body"`` or None (estimated).
        accelerations: ``"euler"`` or None (estimated).
        torques: ``"generalised"``, ``"body"`` or ``"rotor-speeds"``.
    """

    attitude: str
    rates: str | None
    accelerations: str | None
    torques: str


_GROUPS = {
    "attitude": {"euler": ANGLE_COLUMNS, "quaternion": QUATERNION_COLUMNS},
    "rates": {"euler": RATE_COLUMNS, "body": BODY_RATE_COLUMNS},
    "accelerations": {"euler": ACCELERATION_COLUMNS},
    "torques": {
        "generalised": TORQUE_COLUMNS,
        "body": BODY_TORQUE_COLUMNS,
        "rotor-speeds": ROTOR_COLUMNS,
    },
}
_REQUIRED = ("attitude", "torques")


def is_dataset(df: pd.DataFrame) -> bool:
    """Whether ``df`` has exactly the data-set columns (exact derivatives, generalised torques)."""
    return set(map(str, df.columns)) == set(COLUMNS)


def log_content(df: pd.DataFrame, source: str = "log") -> LogContent:
    """Recognise the columns of a log-form table (module docstring).

    Raises:
        DatasetError: no ``t``, a group given twice or incompletely, a required group missing,
            or unknown columns; the message names them and what is expected.
    """
    columns = [str(c) for c in df.columns]
    if "t" not in columns:
        raise DatasetError(f"{source}: missing column 't' (sample times [s])")
    used = {"t"}
    found: dict[str, str | None] = {}
    for group, kinds in _GROUPS.items():
        present = [kind for kind, cols in kinds.items() if any(c in columns for c in cols)]
        if len(present) > 1:
            raise DatasetError(
                f"{source}: {group} given twice ("
                + " and ".join(", ".join(kinds[k]) for k in present)
                + "); give one of them"
            )
        if present:
            missing = [c for c in kinds[present[0]] if c not in columns]
            if missing:
                raise DatasetError(
                    f"{source}: {group} column(s) {', '.join(missing)} missing beside "
                    f"{', '.join(c for c in kinds[present[0]] if c in columns)}"
                )
            used.update(kinds[present[0]])
        elif group in _REQUIRED:
            options = " or ".join(", ".join(cols) for cols in kinds.values())
            raise DatasetError(f"{source}: no {group} columns; a flight log needs {options}")
        found[group] = present[0] if present else None
    extra = [c for c in columns if c not in used]
    if extra:
        raise DatasetError(
            f"{source}: unexpected column(s) {', '.join(extra)}; a flight log has t, attitude "
            "(phi, theta, psi or qw, qx, qy, qz), optional rates (dphi, dtheta, dpsi or p, q, r) "
            "and accelerations (ddphi, ddtheta, ddpsi), and torques (tau_phi, tau_theta, "
            "tau_psi, or tau_x, tau_y, tau_z, or w1, w2, w3, w4)"
        )
    if found["accelerations"] is not None and found["rates"] is None:
        raise DatasetError(f"{source}: accelerations without rates; give the rates too, or neither")
    return LogContent(**found)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# data set -> log form (the simulator's side)
# --------------------------------------------------------------------------------------------


def to_log_form(
    df: pd.DataFrame,
    angle_noise: float = 0.0,
    seed: int | None = None,
    quaternions: bool = False,
    rates: str | None = None,
    rotor_speeds: bool = False,
    mixer: Mixer | None = None,
    params: QuadrotorParams | None = None,
) -> pd.DataFrame:
    """A simulated data set as a flight log would hold it.

    Args:
        df: a data set (:data:`~problems.quadrotor.physics.data.COLUMNS`).
        angle_noise: standard deviation [rad] of Gaussian noise added to each Euler angle
            (before any quaternion conversion).
        seed: seed of that noise (required when ``angle_noise > 0``); the noise is drawn from
            ``SeedSequence(seed, spawn_key=(13,))``, a stream apart from the torque noise's.
        quaternions: write ``qw, qx, qy, qz`` instead of the Euler angles.
        rates: None (no rates: they are estimated), ``"euler"`` (the exact ``dphi, dtheta,
            dpsi``) or ``"body"`` (exact ``p, q, r``); accelerations are never written.
        rotor_speeds: write ``w1..w4`` instead of the generalised torques; the thrust is the
            altitude hold ``m g / (cos phi cos theta)``, raised where the torques need it.
        mixer: the rotor mixer (default :class:`Mixer`).
        params: mass and gravity for the thrust (default: ``df.attrs['simulation']['params']``
            or the paper's).

    Returns:
        The log-form table; ``attrs`` are kept and get ``"log_form"`` (the options).
    """
    df = validate_dataset(df, "data set")
    t = df["t"].to_numpy()
    q = df[list(ANGLE_COLUMNS)].to_numpy()
    tau = df[list(TORQUE_COLUMNS)].to_numpy()
    if not (
        isinstance(angle_noise, int | float) and math.isfinite(angle_noise) and angle_noise >= 0
    ):
        raise ValueError(f"angle_noise must be a non-negative number [rad]; got {angle_noise!r}")
    if rates not in (None, "euler", "body"):
        raise ValueError(f"rates must be None, 'euler' or 'body'; got {rates!r}")
    mixer = mixer or Mixer()
    out: dict[str, np.ndarray] = {"t": t}
    noisy = q
    if angle_noise > 0:
        if seed is None:
            raise ValueError("seed is required when angle_noise > 0 (reproducible noise)")
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(13,)))
        noisy = q + rng.normal(0.0, angle_noise, size=q.shape)
    if quaternions:
        out.update(zip(QUATERNION_COLUMNS, euler_to_quaternions(noisy).T, strict=True))
    else:
        out.update(zip(ANGLE_COLUMNS, noisy.T, strict=True))
    dq = df[list(RATE_COLUMNS)].to_numpy()
    if rates == "euler":
        out.update(zip(RATE_COLUMNS, dq.T, strict=True))
    elif rates == "body":
        out.update(zip(BODY_RATE_COLUMNS, body_rates(q, dq).T, strict=True))
    if rotor_speeds:
        if params is None:
            sim = df.attrs.get("simulation", {})
            params = QuadrotorParams(**sim["params"]) if "params" in sim else QuadrotorParams()
        hover = params.mass * params.gravity / (np.cos(q[:, 0]) * np.cos(q[:, 1]))
        speeds = mixer.rotor_speeds(body_torques(q, tau), hover)
        out.update(zip(ROTOR_COLUMNS, speeds.T, strict=True))
    else:
        out.update(zip(TORQUE_COLUMNS, tau.T, strict=True))
    log = pd.DataFrame(out)
    log.attrs = dict(df.attrs)
    log.attrs["log_form"] = {
        "angle_noise": float(angle_noise),
        "seed": seed,
        "quaternions": bool(quaternions),
        "rates": rates,
        "rotor_speeds": bool(rotor_speeds),
        "mixer": mixer.to_dict() if rotor_speeds else None,
    }
    return log


# --------------------------------------------------------------------------------------------
# log form -> data set (the identification's side)
# --------------------------------------------------------------------------------------------


def decimation_step(n_samples: int, max_samples: int | None) -> int:
    """The step ``k`` keeping every ``k``-th sample so that at most ``max_samples`` remain."""
    if max_samples is None or n_samples <= max_samples:
        return 1
    return int(math.ceil(n_samples / max_samples))


def _numeric(df: pd.DataFrame, columns: tuple[str, ...], source: str) -> np.ndarray:
    """``(N, len(columns))`` finite float64 values (:func:`~problems.quadrotor.physics.data.numeric_column`)."""
    return np.column_stack([numeric_column(df, c, source) for c in columns])


@dataclass(frozen=True)
class DerivedLog:
    """A log with its derivatives estimated, at the full sampling rate.

    Attributes:
        settings: the derivative settings used.
        content: what the log held.
        index: ``(n,)`` rows of the log that have an estimate (the ends are dropped).
        t: ``(n,)`` times; ``q``, ``dq``, ``ddq``, ``tau``: ``(n, 3)``, generalised torques.
        q_measured: ``(n, 3)`` the logged attitude as Euler angles, before any smoothing.
        dt: the sampling interval, or None for irregular sampling.
        n_log: rows of the log.
    """

    settings: DerivativeSettings
    content: LogContent
    index: np.ndarray
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    q_measured: np.ndarray
    dt: float | None
    n_log: int

    def rows(self, index: np.ndarray) -> np.ndarray:
        """``(len(index), 13)`` data-set rows at the given log rows (a subset of ``index``)."""
        where = np.searchsorted(self.index, index)
        return np.column_stack([self.t, self.q, self.dq, self.ddq, self.tau])[where]

    def to_dataset(self, max_samples: int | None = None, source: str = "log") -> pd.DataFrame:
        """The data set, decimated after differentiation to at most ``max_samples`` samples.

        ``attrs["derivatives"]`` records the settings, the samples kept and the step.
        """
        step = decimation_step(self.index.size, max_samples)
        out = validate_dataset(
            pd.DataFrame(self.rows(self.index[::step]), columns=list(COLUMNS)), source
        )
        out.attrs["derivatives"] = {
            **self.settings.to_dict(),
            "spec": self.settings.spec(),
            "content": asdict(self.content),
            "dt": self.dt,
            "samples_in": self.n_log,
            "samples_kept": int(self.index.size),
            "decimation": step,
            "samples_out": int(len(out)),
        }
        return out


def log_times(df: pd.DataFrame, source: str = "log") -> np.ndarray:
    """The log's sample times ``(N,)``, checked: numeric, finite, strictly increasing, N >= 5.

    Raises:
        DatasetError: naming the column and the first offending row.
    """
    if "t" not in df.columns:
        raise DatasetError(f"{source}: missing column 't' (sample times [s])")
    check_log_size(len(df), source)
    t = _numeric(df, ("t",), source)[:, 0]
    if len(t) < MIN_ROWS:
        raise DatasetError(f"{source}: has {len(t)} row(s); a flight log needs at least {MIN_ROWS}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DatasetError(
            f"{source}: column 't' must be strictly increasing; row {bad[0] + 1} has "
            f"t = {shown(t[bad[0] + 1])} after t = {shown(t[bad[0]])}"
        )
    check_sampling(t, source)
    return t


def derive_log(
    df: pd.DataFrame,
    settings: DerivativeSettings,
    mixer: Mixer | None = None,
    source: str = "log",
) -> DerivedLog:
    """Estimate a log's missing derivatives and convert its attitude, rates and torques.

    Args:
        df: the log (module docstring).
        settings: ``"savgol"`` or ``"spline"`` settings (``"auto"`` is resolved by
            :func:`problems.quadrotor.derivative_choice.choose_derivatives`).
        mixer: the rotor mixer, for ``w1..w4`` (default :class:`Mixer`).
        source: the log's name, for messages.

    Raises:
        DatasetError: a malformed log (names the column or row).
        ValueError: settings that cannot be applied (e.g. savgol on irregular sampling).
    """
    content = log_content(df, source)
    t = log_times(df, source)
    if content.attitude == "quaternion":
        q = quaternions_to_euler(_numeric(df, QUATERNION_COLUMNS, source), source)
    else:
        q = _numeric(df, ANGLE_COLUMNS, source)
    q = checked_euler_angles(q, source)  # psi unwrapped, as autopilots wrap it to (-pi, pi]
    torques = _numeric(df, _GROUPS["torques"][content.torques], source)
    if content.torques == "rotor-speeds":
        check_rotor_speeds(torques, ROTOR_COLUMNS, source)

    if content.rates is None:
        smoothed = smooth_signal(t, q, settings, max_order=2)
        keep = smoothed.keep
        q_k, dq, ddq = smoothed.values
    else:
        rates = _numeric(df, _GROUPS["rates"][content.rates], source)
        if content.rates == "body":
            rates = euler_rates(q, rates)
        if content.accelerations is not None:
            keep = np.ones(len(t), dtype=bool)
            q_k, dq = q, rates
            ddq = _numeric(df, ACCELERATION_COLUMNS, source)
        else:
            # measured rates (a gyro) are used as they are; only their derivative is estimated
            smoothed = smooth_signal(t, rates, settings, max_order=1)
            keep = smoothed.keep
            q_k, dq, ddq = q[keep], rates[keep], smoothed.values[1]
    if content.torques == "generalised":
        tau = torques[keep]
    else:
        if content.torques == "rotor-speeds":
            torques = (mixer or Mixer()).body_torques(torques)
        # through the smoothed attitude where there is one: the raw angles' noise would enter
        tau = generalised_torques(q_k, torques[keep])
    return DerivedLog(
        settings,
        content,
        np.flatnonzero(keep),
        t[keep],
        q_k,
        dq,
        ddq,
        tau,
        q[keep],
        sampling_interval(t),
        len(t),
    )


def log_to_dataset(
    df: pd.DataFrame,
    settings: DerivativeSettings,
    mixer: Mixer | None = None,
    max_samples: int | None = None,
    source: str = "log",
) -> pd.DataFrame:
    """A log-form table as a data set with the given (resolved) derivative settings.

    :func:`derive_log`, then :meth:`DerivedLog.to_dataset` (decimated to at most
    ``max_samples``); the log's ``attrs`` are kept.
    """
    out = derive_log(df, settings, mixer, source).to_dataset(max_samples, source)
    out.attrs = {**df.attrs, **out.attrs}
    return out
