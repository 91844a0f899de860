"""Quadrotor data sets: simulate, save, load and validate (Nemes 2016, section 4 training data).

A data set is a table with the columns :data:`COLUMNS` (SI units, radians)::

    t, phi, theta, psi, dphi, dtheta, dpsi, ddphi, ddtheta, ddpsi, tau_phi, tau_theta, tau_psi

sampled at strictly increasing times. The torques are the *generalised* torques of the
Euler-Lagrange equation (:func:`problems.quadrotor.physics.model.inverse_dynamics`), i.e. what the
identification fits. Files are Parquet (``.parquet``) or CSV (``.csv``), chosen by suffix; writes
are atomic (temporary file in the target directory, then ``os.replace``).

:func:`simulate_dataset` records how a data set was made in ``df.attrs["simulation"]``
(trajectory, dt, duration, the physical parameters, noise and seed). Parquet files keep it
(pandas stores ``attrs`` in the file's metadata); CSV files hold the table only.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from evo.atomic import atomic_write
from evo.messages import shown
from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics
from problems.quadrotor.physics.trajectory import make_trajectory, sample_times

__all__ = [
    "PAPER_DT",
    "COLUMNS",
    "ANGLE_COLUMNS",
    "RATE_COLUMNS",
    "ACCELERATION_COLUMNS",
    "TORQUE_COLUMNS",
    "DatasetError",
    "simulate_dataset",
    "simulation_params",
    "validate_dataset",
    "numeric_column",
    "save_dataset",
    "load_dataset",
    "read_table",
    "dataset_arrays",
    "data_digest",
    "MIN_ROWS",
    "MAX_ANGLE",
    "MAX_MAGNITUDE",
]

ANGLE_COLUMNS = ("phi", "theta", "psi")
RATE_COLUMNS = ("dphi", "dtheta", "dpsi")
ACCELERATION_COLUMNS = ("ddphi", "ddtheta", "ddpsi")
TORQUE_COLUMNS = ("tau_phi", "tau_theta", "tau_psi")
#: The columns of a data set, in order.
COLUMNS = ("t", *ANGLE_COLUMNS, *RATE_COLUMNS, *ACCELERATION_COLUMNS, *TORQUE_COLUMNS)

_SUFFIXES = (".parquet", ".csv")
#: The fewest rows a valid data set may have (fewer cannot support an identification).
MIN_ROWS = 5
#: The largest |angle| [rad] accepted: larger is not an attitude in radians (degrees? a unit
#: scaled by mistake?). 100 rad is about 16 turns of unwrapped yaw.
MAX_ANGLE = 100.0
#: The largest |value| accepted in the rate, acceleration and torque columns (SI units): far
#: beyond any vehicle, and small enough that squares and sums of squares never overflow.
MAX_MAGNITUDE = 1e6

#: The sample time of the paper's data set, s (Nemes 2016 samples its manoeuvre at 100 Hz).
PAPER_DT = 0.01


class DatasetError(ValueError):
    """A data set is malformed or cannot be read or written; the message names the culprit."""


def simulate_dataset(
    trajectory: str = "paper",
    dt: float = PAPER_DT,
    duration: float | None = None,
    params: QuadrotorParams | None = None,
    noise: float = 0.0,
    seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    **options: object,
) -> pd.DataFrame:
    """Sample a trajectory and compute its generalised torques by inverse dynamics.

    Args:
        trajectory: a name in :data:`problems.quadrotor.physics.trajectory.TRAJECTORIES`
            (``"paper"``, ``"rest-to-rest"``, ``"excitation"``).
        dt: sample spacing [s] (> 0). Samples at ``t = 0, dt, ..., T`` inclusive, so the paper
            trajectory (T = 3 s) at ``dt = 0.01`` gives 301 rows.
        duration: T [s]; ``None`` = the trajectory's default (3 s paper and rest-to-rest,
            10 s excitation). See :func:`~problems.quadrotor.physics.trajectory.make_trajectory`.
        params: physical parameters (default: the paper's).
        noise: standard deviation [N m] of zero-mean Gaussian *measurement* noise added
            independently to each of the three torque columns ``tau_*`` of every row. The angles,
            rates and accelerations stay exact (they are the commanded trajectory); only the
            measured torques are perturbed.
        seed: an int, ``numpy.random.SeedSequence`` or ``numpy.random.Generator`` for the noise.
            Required when ``noise > 0`` (no unseeded randomness); ignored when ``noise == 0``.
        **options: keyword arguments of the trajectory factory (for example ``omega`` for
            ``"paper"``, ``amplitudes`` for ``"excitation"``); unknown ones are an error.

    Returns:
        A DataFrame with the columns :data:`COLUMNS`, all float64, ``N = floor(T / dt) + 1`` rows.

    Raises:
        ValueError: a bad argument (the message names it and the value).
    """
    if params is None:
        params = QuadrotorParams()
    elif not isinstance(params, QuadrotorParams):
        raise ValueError(f"params must be a QuadrotorParams; got {type(params).__name__}")
    if isinstance(noise, bool) or not isinstance(noise, int | float | np.integer | np.floating):
        raise ValueError(f"noise must be a non-negative finite number; got {shown(noise)}")
    if not (math.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise must be a non-negative finite number; got {shown(noise)}")
    rng = _noise_generator(seed) if noise > 0 else None
    traj = make_trajectory(trajectory, duration, **options)
    t = sample_times(traj.duration, dt)
    q, dq, ddq = traj.angles(t, gravity=params.gravity)
    tau = inverse_dynamics(q, dq, ddq, params)
    if rng is not None:
        tau = tau + rng.normal(0.0, noise, size=tau.shape)
    data = np.column_stack([t, q, dq, ddq, tau])
    df = pd.DataFrame(data, columns=list(COLUMNS))
    df.attrs["simulation"] = {
        "trajectory": trajectory,
        "dt": float(dt),
        "duration": float(traj.duration),
        "params": asdict(params),
        "noise": float(noise),
        "seed": _describe_seed(seed) if noise > 0 else None,
        "options": {k: _jsonable(v) for k, v in options.items()},
    }
    return df


def simulation_params(df: pd.DataFrame) -> QuadrotorParams | None:
    """The vehicle a data set was simulated with (its ``attrs["simulation"]["params"]``, as
    :func:`simulate_dataset` records them), or None when it records none, or none that are valid
    (a file from elsewhere, a hand-edited one)."""
    sim = df.attrs.get("simulation") if hasattr(df, "attrs") else None
    if isinstance(sim, dict) and isinstance(sim.get("params"), dict):
        try:
            return QuadrotorParams(**sim["params"])
        except (TypeError, ValueError):
            return None
    return None


def _describe_seed(seed: object) -> object:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": str(seed.entropy), "spawn_key": list(seed.spawn_key)}
    if isinstance(seed, np.random.Generator):
        return "numpy.random.Generator (state not recorded)"
    return int(seed)  # type: ignore[call-overload]


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    try:
        json.dumps(value)
    except TypeError:
        return repr(value)
    return value


def _noise_generator(
    seed: int | np.random.SeedSequence | np.random.Generator | None,
) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(seed)
    if seed is None:
        raise ValueError(
            "seed is required when noise > 0 (an int, SeedSequence or Generator), so the "
            "noisy data set is reproducible; got None"
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(
            f"seed must be a non-negative int, a SeedSequence or a Generator; got {seed!r}"
        )
    return np.random.default_rng(int(seed))


def numeric_column(df: pd.DataFrame, column: str, source: str = "data set") -> np.ndarray:
    """Column ``column`` of ``df`` as finite float64 values.

    Raises:
        DatasetError: the column is not numeric (booleans included) or has a non-finite value;
            the message names ``source``, the column and the first bad row.
    """
    col = df[column]
    if not (pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)):
        raise DatasetError(f"{source}: column {column!r} must be numeric; got dtype {col.dtype}")
    values = col.to_numpy(dtype=np.float64, na_value=np.nan)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise DatasetError(
            f"{source}: column {column!r} has a non-finite value ({float(values[bad[0]])}) at row "
            f"{bad[0]}" + (f" and {bad.size - 1} more row(s)" if bad.size > 1 else "")
        )
    return values


def validate_dataset(df: pd.DataFrame, source: str = "data set") -> pd.DataFrame:
    """Check a table is a valid data set; return it with the columns cast to float64.

    Checks, in order: every column of :data:`COLUMNS` present (missing ones named), no other
    column (extra ones named), at least :data:`MIN_ROWS` rows, numeric columns, finite values
    (first offending column and row named), strictly increasing ``t`` (first offending row
    named), physical magnitudes (``|angle| <=`` :data:`MAX_ANGLE` rad, rates, accelerations and
    torques ``<=`` :data:`MAX_MAGNITUDE`; column and row named). Rows are numbered from 0 (data
    rows, header excluded). The result has exactly the columns :data:`COLUMNS`, in that order, a
    fresh ``RangeIndex`` and a copy of ``df.attrs``.

    Raises:
        DatasetError: with a message naming ``source`` and the column or row.
    """
    if not isinstance(df, pd.DataFrame):
        raise DatasetError(f"{source}: expected a pandas DataFrame; got {type(df).__name__}")
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise DatasetError(
            f"{source}: missing column(s) {', '.join(missing)}; a data set needs {', '.join(COLUMNS)}"
        )
    extra = [str(c) for c in df.columns if c not in COLUMNS]
    if extra:
        raise DatasetError(
            f"{source}: unexpected column(s) {', '.join(extra)}; a data set has exactly "
            f"{', '.join(COLUMNS)}"
        )
    if df.columns.duplicated().any():
        dup = sorted({str(c) for c in df.columns[df.columns.duplicated()]})
        raise DatasetError(f"{source}: duplicated column(s) {', '.join(dup)}")
    if len(df) < MIN_ROWS:
        raise DatasetError(f"{source}: has {len(df)} row(s); a data set needs at least {MIN_ROWS}")
    out = {c: numeric_column(df, c, source) for c in COLUMNS}
    steps = np.diff(out["t"])
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        r = bad[0] + 1
        raise DatasetError(
            f"{source}: column 't' must be strictly increasing; row {r} has t = "
            f"{float(out['t'][r])} after t = {float(out['t'][r - 1])} at row {r - 1}"
        )
    _check_magnitudes(out, source)
    check_pitch(out["theta"], source)
    result = pd.DataFrame(out, index=pd.RangeIndex(len(df)))
    result.attrs = dict(df.attrs)
    return result


def check_pitch(theta: np.ndarray, source: str) -> None:
    """Refuse ``|theta| >= pi/2``: Z-Y-X Euler angles are singular there (W(q) loses rank), and
    a data set or log holding such pitch angles is almost always in degrees."""
    bad = np.flatnonzero(np.abs(theta) >= math.pi / 2)
    if bad.size:
        raise DatasetError(
            f"{source}: column 'theta' is {float(theta[bad[0]]):.6g} at row {bad[0]}, beyond "
            "pi/2 (Z-Y-X Euler angles are singular there); are the angles in degrees? "
            "expected radians"
        )


def _check_magnitudes(columns: dict[str, np.ndarray], source: str) -> None:
    """Refuse physically meaningless magnitudes: |angle| > MAX_ANGLE, |other| > MAX_MAGNITUDE."""
    limits = [(c, MAX_ANGLE, "rad") for c in ANGLE_COLUMNS]
    limits += [(c, MAX_MAGNITUDE, "in SI units") for c in COLUMNS[4:]]
    for c, limit, unit in limits:
        bad = np.flatnonzero(np.abs(columns[c]) > limit)
        if bad.size:
            raise DatasetError(
                f"{source}: column {c!r} has {float(columns[c][bad[0]]):g} at row {bad[0]}"
                + (f" and {bad.size - 1} more row(s)" if bad.size > 1 else "")
                + f"; expected |{c}| <= {limit:g} {unit} (are the units right?)"
            )


def data_digest(*arrays: np.ndarray) -> str:
    """SHA-256 (hex) identifying arrays of data, e.g. ``(t, q, dq, ddq, tau)``.

    Each array enters as float64 in C order, preceded by its shape, so the digest changes with
    any value, shape or order of the arrays and never with the file format or name.
    """
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise DatasetError(
            f"{path}: unknown data set format {path.suffix or '(no suffix)'!r}; "
            f"use one of {', '.join(_SUFFIXES)}"
        )
    return suffix


def save_dataset(df: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Validate and write a data set atomically; the format follows the suffix.

    ``.parquet`` (pyarrow) or ``.csv`` (shortest round-trip float text, so values survive
    exactly). The file is first written to a temporary file beside ``path`` and then moved into
    place with ``os.replace``, so readers never see a partial file.

    Returns:
        The path written.

    Raises:
        DatasetError: invalid data set, unknown suffix, or a directory that does not exist or
            is not writable.
    """
    path = Path(path)
    suffix = _suffix(path)
    df = validate_dataset(df, source="data set to save")
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise DatasetError(f"{path}: cannot write, directory {str(directory)!r} does not exist")

    def write(fh) -> None:
        if suffix == ".parquet":
            df.to_parquet(fh, index=False, engine="pyarrow")
        else:
            df.to_csv(fh, index=False, float_format="%.17g")

    try:
        return atomic_write(path, write)
    except OSError as exc:
        raise DatasetError(f"{path}: cannot write: {exc.strerror or exc}") from exc


def load_dataset(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read and validate a data set (see :func:`validate_dataset`).

    Raises:
        DatasetError: the file is missing, unreadable, of unknown format, or not a valid data
            set; the message names the file and, where relevant, the column or row.
    """
    return validate_dataset(read_table(path), source=str(path))


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a Parquet or CSV table without validating its columns (e.g. a flight log).

    Raises:
        DatasetError: the file is missing, unreadable or of unknown format.
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.exists():
        raise DatasetError(f"{path}: no such file")
    if not path.is_file():
        raise DatasetError(f"{path}: not a regular file")
    try:
        if suffix == ".parquet":
            df = pd.read_parquet(path, engine="pyarrow")
        else:
            df = pd.read_csv(path)
    except Exception as exc:  # any reader failure becomes a one-line, file-naming error
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DatasetError(f"{path}: cannot read as {suffix[1:]}: {detail}") from exc
    return df


def dataset_arrays(
    df: pd.DataFrame,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split a data set into arrays ``(t, q, dq, ddq, tau)``.

    Returns:
        ``t`` of shape ``(N,)`` and ``q``, ``dq``, ``ddq``, ``tau`` of shape ``(N, 3)``, all
        float64 and C-contiguous, ordered (phi, theta, psi).
    """
    df = validate_dataset(df)

    def block(cols: tuple[str, ...]) -> np.ndarray:
        return np.ascontiguousarray(df[list(cols)].to_numpy(dtype=np.float64))

    return (
        np.ascontiguousarray(df["t"].to_numpy(dtype=np.float64)),
        block(ANGLE_COLUMNS),
        block(RATE_COLUMNS),
        block(ACCELERATION_COLUMNS),
        block(TORQUE_COLUMNS),
    )
