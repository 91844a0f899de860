"""Command-line options and loading of flight logs, shared by ``identify`` and ``simulate``.

A data file is either a data set with exact derivatives (the 13 columns of
:mod:`problems.quadrotor.physics.data`), used as it is, or a flight log
(:mod:`problems.quadrotor.physics.flightlog`), whose derivatives are estimated as ``--derivatives``
says (default ``auto``: chosen by cross-validated torque-fit error) and which is decimated after
differentiation to at most ``--max-samples`` samples.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments._cli import UserError, positive_float, positive_int

__all__ = [
    "FlightData",
    "add_mixer_arguments",
    "add_derivative_arguments",
    "mixer_from_args",
    "load_flight_data",
]


def add_mixer_arguments(p: argparse.ArgumentParser) -> None:
    """``--arm-length``, ``--thrust-factor``, ``--drag-factor``, ``--layout`` (rotor speeds)."""
    from problems.quadrotor.physics import LAYOUTS, Mixer

    d = Mixer()
    g = p.add_argument_group("rotor mixer (logs with rotor speeds w1..w4)")
    g.add_argument("--arm-length", type=positive_float, default=d.arm_length, help="l [m]")
    g.add_argument(
        "--thrust-factor", type=positive_float, default=d.thrust_factor, help="k [N s^2]"
    )
    g.add_argument("--drag-factor", type=positive_float, default=d.drag_factor, help="b [N m s^2]")
    g.add_argument(
        "--layout",
        choices=LAYOUTS,
        default=d.layout,
        help="plus: rotor 1 on +x, 2 on +y, 3 on -x, 4 on -y; x: the same turned by 45 degrees; "
        "rotors 1 and 3 turn clockwise seen from above",
    )


def mixer_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~problems.quadrotor.physics.flightlog.Mixer` of the options."""
    from problems.quadrotor.physics import Mixer

    return Mixer(args.arm_length, args.thrust_factor, args.drag_factor, args.layout)


def _derivatives_type(text: str) -> Any:
    from problems.quadrotor.physics import parse_derivatives

    try:
        return parse_derivatives(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_derivative_arguments(p: argparse.ArgumentParser) -> None:
    """``--derivatives`` and ``--max-samples``."""
    p.add_argument(
        "--derivatives",
        type=_derivatives_type,
        default=None,
        metavar="METHOD[:key=value,...]",
        help="how rates and accelerations missing from a flight log are estimated: 'auto' "
        "(default: Savitzky-Golay windows of 0.1-1.6 s with orders 3-9 and the GCV smoothing "
        "spline, the one whose uniform-partition fit best predicts held-out time blocks), "
        "'savgol:window=N,order=K' (N samples; uniform sampling only), "
        "'savgol:seconds=S,order=K' (a window of S seconds), 'spline' (GCV) or "
        "'spline:lam=X'",
    )
    p.add_argument(
        "--max-samples",
        type=positive_int,
        default=3000,
        help="a flight log is decimated after differentiation (every k-th sample kept) to at "
        "most this many samples (the derivative candidates are scored on them too); the "
        "generalising method then scores chromosomes on at most --evaluation-samples of them "
        "and fits the final model on all",
    )


@dataclass(frozen=True)
class FlightData:
    """A loaded data file.

    Attributes:
        dataset: the 13-column data set.
        derivatives: the choice (``DerivativeChoice.to_dict()`` plus the decimation), or None
            for a data set with exact derivatives.
        noise: ``NoiseFloor.to_dict()`` estimated at the full rate, or None for a data set.
    """

    dataset: Any
    derivatives: dict | None
    noise: dict | None


def load_flight_data(path: Path, args: argparse.Namespace, settings: Any = None) -> FlightData:
    """Load a data set or a flight log (module docstring).

    Args:
        path: the file.
        args: the parsed options (``--derivatives``, ``--max-samples``, the mixer's).
        settings: derivative settings overriding ``args.derivatives`` (e.g. those chosen on the
            training log, applied to a test log).

    Raises:
        UserError: a malformed file, or ``--derivatives`` given for a data set with exact
            derivatives.
    """
    from problems.quadrotor.derivative_choice import prepare_log
    from problems.quadrotor.physics import (
        DatasetError,
        DerivativeSettings,
        is_dataset,
        read_table,
        validate_dataset,
    )

    table = read_table(path)
    if is_dataset(table):
        if args.derivatives is not None and settings is None:
            raise UserError(
                f"--derivatives: {path} is a data set with exact rates and accelerations; "
                "derivatives are estimated only for flight logs (see --help of --data)"
            )
        return FlightData(validate_dataset(table, str(path)), None, None)
    chosen = settings or args.derivatives or DerivativeSettings("auto")
    try:
        dataset, choice, noise = prepare_log(
            table, chosen, mixer_from_args(args), args.max_samples, source=str(path)
        )
    except DatasetError:
        raise
    except ValueError as exc:
        raise UserError(f"{path}: {exc}") from None
    info = {**choice.to_dict(), **dataset.attrs["derivatives"]}
    return FlightData(dataset, info, noise.to_dict())
