"""Write a quadrotor data set: ``python -m experiments.simulate``.

Samples one of the reference trajectories (the paper's crackle-profile flight along the
unit-cube diagonal with a full yaw turn, Nemes 2016 eqs. 19-20; a rest-to-rest version; or an
attitude-excitation sum of sines), computes the generalised torques by exact inverse dynamics
(eqs. 2-3) and writes the table ``t, phi, theta, psi, dphi, ..., tau_psi`` to Parquet or CSV
(atomically). Optionally adds Gaussian measurement noise to the torques and draws PNG figures
like the paper's Figs. 1-5.

Example::

    python -m experiments.simulate --trajectory paper --dt 0.01 --out paper.parquet --plot figs
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from evo.atomic import atomic_write
from experiments._cli import (
    ArgumentParser,
    UserError,
    non_negative_float,
    non_negative_int,
    positive_float,
    run_main,
)
from experiments._flight_data import add_mixer_arguments, mixer_from_args

__all__ = ["build_parser", "main", "write_figures"]

PROG = "python -m experiments.simulate"
_SUFFIXES = (".parquet", ".csv")
_TRAJECTORY_NAMES = ("paper", "rest-to-rest", "excitation")


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (every option documented in ``--help``)."""
    p = ArgumentParser(
        prog=PROG,
        description=(
            "Simulate the quadrotor's rotational dynamics along a reference trajectory and write "
            "a data set with columns t, phi, theta, psi, dphi, dtheta, dpsi, ddphi, ddtheta, "
            "ddpsi, tau_phi, tau_theta, tau_psi (SI units, radians; generalised torques of the "
            "Euler-Lagrange equation). Prints one summary line."
        ),
        epilog=(
            "Trajectories: 'paper' = x = y = z = r(t), psi = 2 pi r(t), r the crackle profile of "
            "the paper's eq. 20 with w = 2 pi / T, T = 3 s (ends moving); 'rest-to-rest' = the "
            "same path on a degree-11 polynomial with derivatives 1..5 zero at both ends "
            "(T = 3 s); 'excitation' = sums of sines in phi, theta, psi covering the (phi, theta) "
            "plane (T = 10 s). Example: "
            f"{PROG} --trajectory paper --dt 0.01 --out paper.parquet --plot figs"
        ),
    )
    p.add_argument(
        "--trajectory",
        choices=_TRAJECTORY_NAMES,
        default=None,
        help="reference trajectory (default: paper; excitation with --excitation-params)",
    )
    p.add_argument(
        "--excitation-params",
        default=None,
        metavar="FILE",
        help="the sum of sines of a parameters file written by experiments.design_excitation "
        "(its excitation.json): the same data set that command wrote, unless --dt, --duration "
        "or the inertias are given (their defaults are then the file's)",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        default=None,
        metavar="SECONDS",
        help="sample spacing; samples t = 0, dt, ..., T inclusive (default: 0.01, which "
        "gives 301 rows for the paper trajectory; the file's with --excitation-params)",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="SECONDS",
        help="flight time T; the flat trajectories are rescaled so they still end at the cube's "
        "far corner (default: 3 for paper and rest-to-rest, 10 for excitation, the file's with "
        "--excitation-params)",
    )
    for axis in ("x", "y", "z"):
        p.add_argument(
            f"--I{axis}",
            type=positive_float,
            default=None,
            metavar="KG_M2",
            help=f"principal moment of inertia about the body {axis} axis (default: 0.6, "
            "the paper's value, or the file's with --excitation-params; unequal values such as "
            "0.5/0.7/0.9 make the identification meaningful)",
        )
    p.add_argument(
        "--noise",
        type=non_negative_float,
        default=0.0,
        metavar="STD",
        help="standard deviation [N m] of zero-mean Gaussian measurement noise added to the "
        "three torque columns only; angles, rates and accelerations stay exact "
        "(default: %(default)s, no noise)",
    )
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        metavar="S",
        help="seed of the noise generator; without it a fresh seed is drawn and printed in the "
        "summary so the run can be repeated (ignored without --noise)",
    )
    p.add_argument(
        "--window",
        type=_window_type,
        default=None,
        metavar="T0,T1",
        help="keep only the samples with T0 <= t <= T1 [s] (e.g. a test window of the flight)",
    )
    g = p.add_argument_group(
        "flight-log form (what a real log holds; experiments.identify estimates the rest)"
    )
    g.add_argument(
        "--log-form",
        action="store_true",
        help="write t, the attitude and the torques only, without the exact rates and "
        "accelerations",
    )
    g.add_argument(
        "--angle-noise",
        type=non_negative_float,
        default=0.0,
        metavar="RAD",
        help="standard deviation of Gaussian noise on each Euler angle (log form only; seeded "
        "by --seed, a stream apart from the torque noise's)",
    )
    g.add_argument(
        "--quaternions", action="store_true", help="attitude as qw, qx, qy, qz (log form only)"
    )
    g.add_argument(
        "--body-rates", action="store_true", help="add the exact body rates p, q, r (log form only)"
    )
    g.add_argument(
        "--rotor-speeds",
        action="store_true",
        help="rotor speeds w1..w4 [rad/s] instead of torques, through the mixer below; thrust "
        "m g / (cos phi cos theta), raised where the torques need it (log form only)",
    )
    add_mixer_arguments(p)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="output file, .parquet or .csv (format by suffix); written atomically, replacing "
        "an existing file",
    )
    p.add_argument(
        "--plot",
        default=None,
        metavar="DIR",
        help="also write PNG figures like the paper's Figs. 1-5 into DIR (created if missing): "
        "fig1_profile.png (the motion profile r(t) and its derivatives up to pop; for "
        "'excitation' the covered (phi, theta) plane), fig2_torques.png, fig3_roll.png, "
        "fig4_pitch.png, fig5_yaw.png (each angle with its rate and acceleration)",
    )
    return p


def _window_type(text: str) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0,T1 in seconds, got {text!r}") from None
    if not (np.isfinite(t0) and np.isfinite(t1) and 0 <= t0 < t1):
        raise argparse.ArgumentTypeError(f"expected 0 <= T0 < T1, got {text!r}")
    return t0, t1


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit code (user mistakes raise, see ``run_main``)."""
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    if out.suffix.lower() not in _SUFFIXES:
        raise UserError(
            f"--out {args.out}: unknown data set format {out.suffix or '(no suffix)'!r}; "
            f"use one of {', '.join(_SUFFIXES)}"
        )
    plot_dir = Path(args.plot) if args.plot is not None else None
    if plot_dir is not None and plot_dir.exists() and not plot_dir.is_dir():
        raise UserError(f"--plot {args.plot}: exists and is not a directory")

    from problems.quadrotor.physics import QuadrotorParams, save_dataset, simulate_dataset

    excitation, designed_for = _excitation_params(args)
    if args.trajectory is None:
        args.trajectory = "paper" if excitation is None else "excitation"
    if args.dt is None:
        args.dt = 0.01 if excitation is None else excitation.dt

    log_only = [
        flag
        for flag, on in (
            ("--angle-noise", args.angle_noise > 0),
            ("--quaternions", args.quaternions),
            ("--body-rates", args.body_rates),
            ("--rotor-speeds", args.rotor_speeds),
        )
        if on
    ]
    if log_only and not args.log_form:
        raise UserError(f"{', '.join(log_only)}: only with --log-form")
    base = designed_for or QuadrotorParams()
    params = replace(
        base,
        Ix=base.Ix if args.Ix is None else args.Ix,
        Iy=base.Iy if args.Iy is None else args.Iy,
        Iz=base.Iz if args.Iz is None else args.Iz,
    )
    seed = args.seed
    if (args.noise > 0 or args.angle_noise > 0) and seed is None:
        seed = int(np.random.SeedSequence().entropy)
    try:
        if excitation is not None:
            from problems.excitation.dataset import excitation_dataset

            df = excitation_dataset(excitation, params, args.noise, seed, args.dt, args.duration)
        else:
            df = simulate_dataset(
                args.trajectory,
                dt=args.dt,
                duration=args.duration,
                params=params,
                noise=args.noise,
                seed=seed,
            )
    except ValueError as exc:  # simulate_dataset raises ValueError only for bad arguments
        raise UserError(f"cannot simulate: {exc}") from None
    if args.window is not None:
        t = df["t"].to_numpy()
        keep = (t >= args.window[0] - 1e-9 * args.dt) & (t <= args.window[1] + 1e-9 * args.dt)
        if keep.sum() < 5:
            raise UserError(f"--window {args.window[0]:g},{args.window[1]:g}: fewer than 5 samples")
        attrs = dict(df.attrs)
        df = df.loc[keep].reset_index(drop=True)
        df.attrs = attrs
    duration = float(df["t"].iloc[-1])
    if args.log_form:
        from problems.quadrotor.physics import to_log_form

        log = to_log_form(
            df,
            angle_noise=args.angle_noise,
            seed=seed,
            quaternions=args.quaternions,
            rates="body" if args.body_rates else None,
            rotor_speeds=args.rotor_speeds,
            mixer=mixer_from_args(args),
            params=params,
        )
        _save_log(log, out)
    else:
        save_dataset(df, out)
    summary = (
        f"wrote {len(df)} rows to {out} (trajectory {args.trajectory}, dt {args.dt:g} s, "
        f"t {float(df['t'].iloc[0]):g}..{duration:g} s, Ix {params.Ix:g} Iy {params.Iy:g} Iz {params.Iz:g} kg m^2, "
        + (f"torque noise {args.noise:g} N m seed {seed}" if args.noise > 0 else "no noise")
        + (f", log form: {', '.join(log.columns)}" if args.log_form else "")
        + (f", angle noise {args.angle_noise:g} rad" if args.angle_noise > 0 else "")
        + ")"
    )
    if plot_dir is not None:
        figures = write_figures(df, args.trajectory, plot_dir, duration=args.duration)
        summary += f"; {len(figures)} figures in {plot_dir}"
    print(summary, flush=True)
    return 0


def _excitation_params(args: argparse.Namespace) -> tuple[Any, Any]:
    """The file's ``(SineExcitation, QuadrotorParams or None)``, or ``(None, None)``."""
    if args.excitation_params is None:
        return None, None
    if args.trajectory not in (None, "excitation"):
        raise UserError(
            f"--excitation-params: a sum-of-sines excitation; not with --trajectory {args.trajectory}"
        )
    from problems.excitation.document import load_excitation, load_vehicle_params

    # a bad file raises ExcitationDocumentError naming the file and field: a user error (_cli)
    return load_excitation(args.excitation_params), load_vehicle_params(args.excitation_params)


def _save_log(log: object, out: Path) -> None:
    """Write a log-form table atomically (Parquet keeps its ``attrs``)."""

    def write(fh) -> None:
        if out.suffix.lower() == ".parquet":
            log.to_parquet(fh, index=False, engine="pyarrow")  # type: ignore[attr-defined]
        else:
            log.to_csv(fh, index=False, float_format="%.17g")  # type: ignore[attr-defined]

    atomic_write(out, write)


# --------------------------------------------------------------------------------------------
# figures (the paper's Figs. 1-5)
# --------------------------------------------------------------------------------------------


def _save_figure(fig: object, path: Path) -> None:
    """Render a matplotlib Figure to PNG atomically (temporary file, then ``os.replace``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)  # attach a non-interactive canvas; no pyplot global state
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))  # type: ignore[attr-defined]


def _stacked(
    t: np.ndarray, series: Sequence[tuple[str, np.ndarray]], title: str, xlabel: str = "t [s]"
):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 1.6 * len(series) + 0.8), layout="constrained")
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, y) in zip(axes, series, strict=True):
        ax.plot(t, y, lw=1.2)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(title)
    return fig


def write_figures(
    df: object, trajectory: str, directory: str | os.PathLike[str], duration: float | None = None
) -> list[Path]:
    """Write PNG figures like the paper's Figs. 1-5 for a data set.

    Args:
        df: a data set (``pandas.DataFrame`` with the columns of ``problems.quadrotor.physics.data``).
        trajectory: the trajectory name it was simulated from (for Fig. 1's motion profile).
        directory: output directory (created if missing).
        duration: the trajectory's duration as passed to the simulation (``None`` = default).

    Returns:
        The paths written: ``fig1_profile.png`` ... ``fig5_yaw.png``.
    """
    from problems.quadrotor.physics import FlatOutputTrajectory, dataset_arrays, make_trajectory

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    t, q, dq, ddq, tau = dataset_arrays(df)  # type: ignore[arg-type]
    paths: list[Path] = []

    traj = make_trajectory(trajectory, duration)
    if isinstance(traj, FlatOutputTrajectory):
        fine = np.linspace(t[0], t[-1], max(600, t.size))
        r = traj.profile.derivatives(fine, 6)
        names = [
            "pop p(t)",
            "crackle c(t)",
            "snap s(t)",
            "jerk j(t)",
            "acc. a(t)",
            "vel. v(t)",
            "disp. r(t)",
        ]
        fig = _stacked(
            fine,
            [(n, r[6 - i]) for i, n in enumerate(names)],
            f"Fig. 1: motion profile r(t) and its derivatives ({trajectory})",
        )
    else:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(5.5, 5.0), layout="constrained")
        ax = fig.subplots()
        ax.plot(q[:, 0], q[:, 1], lw=0.8)
        ax.set_xlabel("phi [rad]")
        ax.set_ylabel("theta [rad]")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        fig.suptitle(f"Fig. 1: attitude coverage of the (phi, theta) plane ({trajectory})")
    paths.append(directory / "fig1_profile.png")
    _save_figure(fig, paths[-1])

    fig = _stacked(
        t,
        [
            ("tau_phi [N m]", tau[:, 0]),
            ("tau_theta [N m]", tau[:, 1]),
            ("tau_psi [N m]", tau[:, 2]),
        ],
        "Fig. 2: generalised torques (training output)",
    )
    paths.append(directory / "fig2_torques.png")
    _save_figure(fig, paths[-1])

    for number, (i, name, symbol) in enumerate(
        [(0, "roll", "phi"), (1, "pitch", "theta"), (2, "yaw", "psi")], start=3
    ):
        fig = _stacked(
            t,
            [
                (f"{symbol} [rad]", q[:, i]),
                (f"d{symbol} [rad/s]", dq[:, i]),
                (f"dd{symbol} [rad/s^2]", ddq[:, i]),
            ],
            f"Fig. {number}: {name} (training input)",
        )
        paths.append(directory / f"fig{number}_{name}.png")
        _save_figure(fig, paths[-1])
    return paths


if __name__ == "__main__":
    run_main(main)
