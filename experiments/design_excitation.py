"""Design an attitude excitation for the identification: ``python -m experiments.design_excitation``.

Runs the GA on :class:`problems.excitation.problem.ExcitationProblem`: the amplitudes,
frequencies and phases of a sum-of-sines attitude excitation (and with ``--yaw-ramp`` a
constant yaw rate added to psi), searched for the information it
gives the identification at reference partitions (D-criterion and/or condition number of the
regression matrix; or, with ``--objectives prediction,...`` and ``--representative`` flights, how
well a reference fit on it predicts those flights), within limits on angles and rates, over a
fixed duration and sampling, under the constraint that the rotors can fly every sample
(feasibility first, Deb 2000). ``--model-class`` (default ``greybox``, the class of
``experiments.identify``'s default method) sets the class the criteria are computed in; with
``--objectives prediction,uniform-ls --select baselines`` the design is the front member whose
worse expected error gains most over the best flyable baseline's. Writes to ``--out``:

* ``excitation.json``: the designed parameters (``experiments.simulate --excitation-params``
  rebuilds the flight from it), the limits, the vehicle and the assessment;
* ``excitation.parquet``: the designed flight as a data set (the table ``experiments.simulate``
  writes);
* ``front.parquet``, ``history.parquet``: the GA's final feasible front and its history;
* ``excitation.png``: the flight against the vehicle's limits (angles, rates, the rotors'
  squared speeds);

and prints the design beside the default sum of sines of the same duration and samples.

Example::

    python -m experiments.design_excitation --out results/excitation
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

from evo.backends.cli import add_backend_arguments, backend_from_args
from experiments._cli import (
    ArgumentParser,
    UserError,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
    run_main,
)
from experiments._flight_data import add_mixer_arguments, mixer_from_args

__all__ = ["build_parser", "main"]

PROG = "python -m experiments.design_excitation"


def _objectives_type(text: str) -> tuple[str, ...]:
    from problems.excitation.problem import OBJECTIVES

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in OBJECTIVES]
    if not names or unknown or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"expected distinct names among {', '.join(OBJECTIVES)} separated by commas, got {text!r}"
        )
    return names


def build_parser() -> argparse.ArgumentParser:
    """The command's argument parser (every option documented in ``--help``)."""
    from evo.config import PRESETS
    from problems.excitation.design import RAMP_MAX_YAW_RATE, ExcitationLimits
    from problems.excitation.problem import MODEL_CLASSES, OBJECTIVES

    d = ExcitationLimits()
    p = ArgumentParser(
        prog=PROG,
        description=(
            "Design a sum-of-sines attitude excitation (amplitudes, frequencies and phases per "
            "angle) that makes the quadrotor identification well posed: minimal D-criterion "
            "and/or condition number of the regression matrix at uniform 5-membership "
            "partitions over the admissible angle box, within angle and rate limits, flyable "
            "by the rotors at every sample. Prints the design beside the default sum of sines "
            "of the same duration and samples."
        ),
        epilog=f"Example: {PROG} --out results/excitation",
    )
    g = p.add_argument_group("excitation and limits")
    g.add_argument("--duration", type=positive_float, default=d.duration, help="flight time T [s]")
    g.add_argument("--dt", type=positive_float, default=d.dt, help="sample spacing [s]")
    g.add_argument("--terms", type=positive_int, default=d.terms, help="sine terms per angle (1-8)")
    g.add_argument(
        "--max-angle", type=positive_float, default=d.max_angle, help="|phi|, |theta| limit [rad]"
    )
    g.add_argument("--max-yaw", type=positive_float, default=d.max_yaw, help="|psi| limit [rad]")
    g.add_argument(
        "--max-rate",
        type=positive_float,
        default=d.max_rate,
        help="limit on the roll and pitch rates |dphi|, |dtheta| [rad/s]",
    )
    g.add_argument(
        "--max-yaw-rate",
        type=positive_float,
        default=None,
        help="limit on the yaw rate |dpsi|, ramp included [rad/s] (default: with --yaw-ramp "
        f"{RAMP_MAX_YAW_RATE:.3g}, a flight controller's yaw-rate limit; without it --max-rate)",
    )
    g.add_argument(
        "--yaw-ramp",
        action=argparse.BooleanOptionalAction,
        default=d.yaw_ramp,
        help="search a constant yaw rate in [0, --max-yaw-rate] added to psi (one more gene); "
        "--max-yaw then bounds the sines' part of psi only",
    )
    g.add_argument(
        "--min-frequency",
        type=positive_float,
        default=d.min_frequency,
        help="lowest term frequency [Hz]",
    )
    g.add_argument(
        "--max-frequency",
        type=positive_float,
        default=d.max_frequency,
        help="highest term frequency [Hz]",
    )
    g = p.add_argument_group("vehicle")
    for axis, value in (("x", 0.5), ("y", 0.7), ("z", 0.9)):
        g.add_argument(
            f"--I{axis}",
            type=positive_float,
            default=value,
            metavar="KG_M2",
            help=f"principal moment of inertia about the body {axis} axis",
        )
    g.add_argument(
        "--mass", type=positive_float, default=6.0, help="m [kg] (the thrust holds the altitude)"
    )
    g.add_argument(
        "--max-rotor-speed",
        type=positive_float,
        default=None,
        metavar="RAD_S",
        help="upper limit on every rotor speed [rad/s] (default: none; only w^2 >= 0 is required)",
    )
    add_mixer_arguments(p)
    g = p.add_argument_group("search")
    g.add_argument(
        "--objectives",
        type=_objectives_type,
        default="d-optimal,condition",  # argparse converts it by the type, as typed text
        metavar="NAMES",
        help="objectives, comma-separated: d-optimal, condition, prediction, uniform-ls (the "
        "last two need --representative or --representative-draws)",
    )
    g.add_argument(
        "--select",
        choices=[*sorted(OBJECTIVES), "product", "baselines"],
        default="d-optimal",
        help="which member of the final front is the design: the lowest D-criterion "
        "(d-optimal), condition number (condition), prediction error (prediction) or uniform + "
        "least-squares prediction error (uniform-ls), which must be among --objectives; or the "
        "lowest product of the last two (product, both among --objectives), or the lowest of "
        "the larger of their ratios to the best flyable baseline's (baselines: the paper's "
        "manoeuvre, the default sum of sines and a random multisine at their largest flyable "
        "amplitudes, scored on the same flights)",
    )
    g.add_argument(
        "--representative",
        nargs="+",
        default=None,
        metavar="FILE",
        help="data sets (.parquet or .csv, the experiments.simulate schema) of flights the "
        "vehicle is meant to fly, for the prediction objective: the error with which uniform "
        "partitions fitted on a candidate predict them (their angles, rates and accelerations "
        "are used; the torques are the nominal vehicle's). Never pass the flights you will "
        "test the identified models on",
    )
    g.add_argument(
        "--representative-draws",
        type=positive_int,
        default=None,
        metavar="N",
        help="instead of --representative files: N flights drawn from the test-flight "
        "distribution of problems/excitation/flight_distribution.py with its design seed "
        "(never the test flights' seed), every 8th sample",
    )
    g.add_argument(
        "--model-class",
        choices=list(MODEL_CLASSES),
        default="greybox",
        help="the model class of every criterion: greybox (default: experiments.identify's "
        "default method, the rigid body plus a ridge-penalised B-spline correction; the "
        "prediction objective is its expected error under --noise on the representative "
        "flights, the D-criterion and condition number the smooth class's), paper (Zadeh, 5 "
        "memberships, the paper's 172 parameters; the designs of issue 15) or smooth (the class "
        "search's: cubic B-splines, 2 knots, every entry on phi and theta, 288 parameters)",
    )
    g.add_argument(
        "--noise",
        type=non_negative_float,
        default=0.0,
        metavar="FRACTION",
        help="for the prediction objective: the torque noise the identification will see, as a "
        "fraction of the flight's torque RMS (0.01 = 1 %%); the objective is then the expected "
        "prediction error under it (bias plus the noise's share) at the identification's "
        "regularisation strength that predicts best; 0: the bias alone",
    )
    g.add_argument(
        "--generations",
        type=positive_int,
        default=60,
        help="GA generations (docs/excitation.md says why 60)",
    )
    g.add_argument("--seed", type=non_negative_int, default=0, help="GA seed")
    g.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="general-v1",
        help="GA preset (default general-v1: the preset docs/excitation.md's designs were made "
        "with; general since issue 25 is the better engine for new work)",
    )
    g.add_argument("--bits", type=positive_int, default=12, help="bits per gene")
    add_backend_arguments(p)
    p.add_argument(
        "--out",
        default="results/excitation",
        metavar="DIR",
        help="output directory (created if missing); files are written atomically",
    )
    return p


def _problem(args: argparse.Namespace):
    from problems.excitation.assessment import Vehicle
    from problems.excitation.design import ExcitationLimits
    from problems.excitation.problem import ExcitationProblem
    from problems.quadrotor.physics import QuadrotorParams

    try:
        limits = ExcitationLimits(
            duration=args.duration,
            dt=args.dt,
            terms=args.terms,
            max_angle=args.max_angle,
            max_yaw=args.max_yaw,
            max_rate=args.max_rate,
            max_yaw_rate=args.max_yaw_rate,
            yaw_ramp=args.yaw_ramp,
            min_frequency=args.min_frequency,
            max_frequency=args.max_frequency,
        )
        vehicle = Vehicle(
            QuadrotorParams(mass=args.mass, Ix=args.Ix, Iy=args.Iy, Iz=args.Iz),
            mixer_from_args(args),
            args.max_rotor_speed,
        )
        representative = _representative(args.representative)
        if args.representative_draws is not None:
            from problems.excitation.flight_distribution import design_representatives

            representative = design_representatives(args.representative_draws, vehicle=vehicle)
        return ExcitationProblem(
            limits,
            vehicle,
            args.objectives,
            bits=args.bits,
            representative=representative,
            noise=args.noise,
            model_class=args.model_class,
            # the paper class keeps scoring infeasible candidates, so issue 15's designs
            # reproduce bit for bit; the engine ranks them by their violation alone
            score_infeasible=args.model_class == "paper",
        )
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _representative(paths: Sequence[str] | None):
    """The ``--representative`` flights, or None; UserError naming a bad file."""
    if paths is None:
        return None
    from problems.excitation.prediction import RepresentativeFlights
    from problems.quadrotor.physics import dataset_arrays, load_dataset

    motions = {}
    for path in paths:
        try:
            _, q, dq, ddq, _ = dataset_arrays(load_dataset(path))
        except (OSError, ValueError) as exc:
            raise UserError(f"--representative: {exc}") from None  # the message names the file
        motions[str(path)] = (q, dq, ddq)
    return RepresentativeFlights.from_arrays(motions)


def _row(name: str, a) -> str:
    i = a.information
    return (
        f"{name:<22} {i.d_criterion:>11.4f} {10.0**i.log10_cond:>12.4g} {i.rank:>4d}/{i.n_linear:<4d} "
        f"{100 * a.flyable_fraction:>8.1f} % {a.violation:>10.4g}"
    )


def _prediction_entry(predictions: dict, name: str, problem) -> dict:
    """The prediction criterion's record for ``excitation.json`` (empty without flights)."""
    if not predictions:
        return {}
    flights = problem.representative
    return {
        "prediction_error": predictions[name],
        "representative_flights": {"names": list(flights.names), "sha256": flights.digest()},
        "prediction_noise": problem.noise,
    }


def _ls_entry(ls_predictions: dict, name: str) -> dict:
    """The uniform + LS criterion's record (empty without the objective)."""
    return {"ls_prediction_error": ls_predictions[name]} if ls_predictions else {}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit code (user mistakes raise, see ``run_main``)."""
    args = build_parser().parse_args(argv)
    both = args.select in ("product", "baselines")
    if both and not {"prediction", "uniform-ls"} <= set(args.objectives):
        raise UserError(
            f"--select {args.select}: needs prediction and uniform-ls among --objectives "
            f"{','.join(args.objectives)}"
        )
    if not both and args.select not in args.objectives:
        raise UserError(
            f"--select {args.select}: not among --objectives {','.join(args.objectives)}"
        )
    if args.noise > 0 and not {"prediction", "uniform-ls"} & set(args.objectives):
        raise UserError(
            f"--noise {args.noise:g}: only the prediction objective uses it; got --objectives "
            f"{','.join(args.objectives)}"
        )
    if args.representative and args.representative_draws is not None:
        raise UserError("--representative and --representative-draws: give one of them")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {args.out}: exists and is not a directory")
    problem = _problem(args)

    import evo
    from evo.config import Termination, preset
    from experiments._results import atomic_write_parquet
    from problems.excitation.assessment import assess_motion
    from problems.excitation.choice import choose_design
    from problems.excitation.dataset import excitation_dataset
    from problems.excitation.document import save_excitation
    from problems.quadrotor.physics import excitation_trajectory, save_dataset

    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=preset(args.preset),
        termination=Termination(generations=args.generations),
        seed=args.seed,
        backend=backend_from_args(args),
    )
    seconds = time.perf_counter() - start
    chosen = choose_design(problem, result, args.select)  # NoFeasibleDesign: a user error
    excitation, designed = chosen.excitation, chosen.assessment
    limits = problem.limits
    q, dq, ddq = excitation_trajectory(limits.duration).angles(limits.times())
    default = assess_motion(
        q, dq, ddq, limits, problem.vehicle, problem.penalty, problem.lam,
        reference=problem.reference,
    )  # fmt: skip

    predictions, ls_predictions = {}, {}
    if "prediction" in problem.objectives:
        predictions = {
            "designed": 10.0 ** problem.prediction(*excitation.motion()),
            "default sum of sines": 10.0 ** problem.prediction(q, dq, ddq),
        }
    if "uniform-ls" in problem.objectives:
        ls_predictions = {
            "designed": 10.0 ** problem.ls_prediction(*excitation.motion()),
            "default sum of sines": 10.0 ** problem.ls_prediction(q, dq, ddq),
        }

    out.mkdir(parents=True, exist_ok=True)
    save_excitation(
        excitation,
        out / "excitation.json",
        limits=limits.to_dict(),
        vehicle=problem.vehicle.to_dict(),
        design={
            "objectives": list(problem.objectives),
            "select": args.select,
            "generations": args.generations,
            "seed": args.seed,
            "preset": args.preset,
            # the name (greybox: its D-criterion and condition number are the smooth class's)
            "model_class": {"name": problem.model_class, **problem.reference.to_dict()},
            "evaluations": result.evaluations,
            "genes": [int(v) for v in chosen.genes],
        },
        assessment={
            **designed.to_dict(),
            **_prediction_entry(predictions, "designed", problem),
            **_ls_entry(ls_predictions, "designed"),
        },
        default_sum_of_sines={
            **default.to_dict(),
            **_prediction_entry(predictions, "default sum of sines", problem),
            **_ls_entry(ls_predictions, "default sum of sines"),
        },
    )
    save_dataset(excitation_dataset(excitation, problem.vehicle.params), out / "excitation.parquet")
    atomic_write_parquet(result.front_frame(), out / "front.parquet")
    atomic_write_parquet(result.history, out / "history.parquet")
    from experiments._excitation_plot import write_excitation_figure

    write_excitation_figure(excitation, limits, problem.vehicle, out / "excitation.png")

    n = limits.times().shape[0]
    print(
        f"designed in {seconds:.1f} s ({result.evaluations} evaluations, {args.generations} "
        f"generations, {len(result.front_genes)} feasible designs on the front; {args.select} chosen); "
        f"{limits.duration:g} s, {n} samples, reference partitions: {problem.reference.family} "
        f"with {problem.reference.knots} knots, uniform, "
        f"over |phi|, |theta| <= {limits.max_angle:g}, |psi| <= {limits.max_yaw:g} rad; "
        + (
            f"yaw ramp {excitation.yaw_rate:.3g} rad/s (at most {limits.max_yaw_rate:g})"
            if limits.yaw_ramp
            else "no yaw ramp"
        )
    )
    print(
        f"{'excitation':<22} {'D-criterion':>11} {'cond(A)':>12} {'rank':>9} {'flyable':>10} {'violation':>10}"
        + (f" {'prediction':>10}" if predictions else "")
    )
    for name, assessment in (("designed", designed), ("default sum of sines", default)):
        extra = f" {100 * predictions[name]:>8.3g} %" if predictions else ""
        print(_row(name, assessment) + extra)
    ratio = 10.0 ** (default.information.log10_cond - designed.information.log10_cond)
    print(
        f"condition number {ratio:.3g}x lower than the default's; wrote excitation.json, "
        f"excitation.parquet, front.parquet, history.parquet, excitation.png to {out}"
    )
    return 0


if __name__ == "__main__":
    run_main(main)
