"""Does a designed excitation identify better? Designed vs default sum of sines vs paper (issue 15).

Training flights of the same duration and samples (default 10 s at dt = 0.02 s, 501 samples),
for the same vehicle (inertias 0.5 / 0.7 / 0.9 kg m^2, the default mixer):

* ``designed``: the excitation designed by the GA (``evo.run`` on an ``ExcitationProblem``, the
  design chosen by :func:`problems.excitation.choice.choose_design`), or one row per
  ``--params`` file (written by ``experiments.design_excitation``);
* ``default sines``: the default sum of sines of ``experiments.simulate --trajectory
  excitation``, which the rotors cannot fly (17.8 % of its samples): the issue's comparison;
* ``flyable default``: the same sum of sines with its amplitudes times the largest factor the
  rotors fly (:func:`problems.excitation.scaling.flyable_scale`, 0.18): the default's shape as
  the vehicle can fly it;
* ``slow flyable default``: the same with every frequency halved first (factor 0.71), the rule
  of the ``slow sines`` held-out flight below: the default's path flown at half speed;
* ``paper``: the paper's flat-output flight, rescaled to the same duration.

The training torques carry ``--noise``, a fraction of each flight's own torque RMS (the
identification cases' convention); each ``--seed`` draws that noise and seeds the GA, one
comparison per seed, summarised at the end per method (held-out error per seed and flight, the
medians, and in how many seeds each design beats each other training flight).

Held-out flights (noise free), built by a rule fixed before any comparison was made, each flown
by the same vehicle at every sample (:mod:`problems.excitation.flyability`):

* ``sines``: :data:`TEST_SINES` (frequencies and phases of no training flight) with its
  amplitudes times the largest factor the rotors fly with |phi|, |theta| within the design's
  angle limit (:func:`~problems.excitation.scaling.flyable_scale`);
* ``slow sines``: the same sum of sines with every frequency halved, scaled by the same rule:
  the rotors bound the accelerations, about ``A (2 pi f)^2``, so a slower flight reaches larger
  angles and the two together probe the fast-and-small and the slow-and-large ends of what can
  be flown;
* ``paper``: the paper's flight (a 2 pi yaw turn near hover, at yaw rates the sums of sines
  do not reach) over the shortest whole-second duration, from the training duration on, that
  the rotors fly (:func:`~problems.excitation.scaling.shortest_flyable_duration`).

``--held-out validation`` replaces them by flights built by the same rules from
:data:`VALIDATION_SINES` and from the paper's path on the rest-to-rest profile
(``rest-to-rest``): the flights on which design settings are compared, so that the test flights
serve for testing only.

(The single test flight used before, :data:`TEST_SINES` at its full amplitudes, is flown at
83.4 % of its samples only: a benchmark on an unflyable test flight rewards unflyable training
flights.)

Reported per training flight: the D-criterion (``D box``), rank and condition number of ``A``
at the reference partitions (uniform, 5 memberships) over the admissible angle box (the
design's criterion), rank and condition number over the flight's own range (what the
identification sees), the fraction of flyable samples and the design's constraint violation
(against the default limits). ``D box at noise`` is ``D box + 2 ln(torque RMS)``, the
D-criterion of ``A / RMS``: the information per unit of this benchmark's noise, whose standard
deviation is proportional to the flight's torque RMS (a flight twice as large carries twice the
noise, so its size alone no longer counts). Per training flight and identification method: the relative RMS
torque error on each held-out flight, on all of them together (``held-out %``:
``||tau_model - tau||_F / ||tau||_F`` over their samples joined) and the worst entry of
``|D(q) - J(q)|`` in % of max |J| on their joint (phi, theta) support (``D err %``, the entry
``worst``). Methods:
uniform partitions with plain least squares (``uniform+LS``), uniform partitions with the
generalising method's regularised fit (``uniform+smooth``), and the generalising method's GA
(``generalising``, ``--generations``).

Run: ``python -m benchmarks.bench_excitation [--params a/excitation.json ...] [--noise 0.01]
[--seed 0 1 2 3 4] [--generations 5] [--held-out test|validation] [--csv rows.csv]``.

**Issue 27's judgement** (``--distribution``): the design against the flyable baselines of
:mod:`problems.excitation.baselines` (the paper's manoeuvre, the default sum of sines and a
random-phase multisine, each at its largest flyable amplitude), tested on the 20 flights of
:mod:`problems.excitation.flight_distribution` (``TEST_SEED``, fixed before any comparison),
with the identification's model classes: ``bspline-ls`` (uniform cubic B-splines, least
squares), ``smooth`` (the class search), ``smooth-ga`` (the class search and the GA,
``--generations``), ``greybox`` (``experiments.identify``'s default since issue 29) and
``rigid-body`` (the white-box). The design is ``--params`` or made in-process by ``--criterion``
(:data:`CRITERIA`). Per method: the median test error over the flights (each flight's error the
median over ``--seed``), design against each baseline, the Wilcoxon signed-rank p-value and the
share of flights the design wins (:mod:`problems.excitation.comparison`). Run:
``python -m benchmarks.bench_excitation --distribution --criterion expected-error --noise 0.01
--seed 0 1 2``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

import evo
from benchmarks.bench_generalisation import (
    bspline_least_squares,
    generalising_method,
    greybox_method,
    rigid_body_method,
    smooth_ga_method,
    smooth_method,
    uniform_least_squares,
)
from evo.config import Termination, preset
from experiments._cli import non_negative_float
from problems.excitation.assessment import Vehicle, assess_motion
from problems.excitation.baselines import flyable_baselines
from problems.excitation.choice import choose_design
from problems.excitation.comparison import paired_comparison, per_flight_errors
from problems.excitation.dataset import excitation_dataset
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.document import load_excitation
from problems.excitation.flight_distribution import (
    N_TEST_FLIGHTS,
    TEST_SEED,
    design_representatives,
    draw_flights,
    motion_dataset,
)
from problems.excitation.flyability import flyability
from problems.excitation.prediction import RepresentativeFlights
from problems.excitation.problem import ExcitationProblem
from problems.excitation.scaling import flyable_scale, scaled, shortest_flyable_duration
from problems.quadrotor.assessment import inertia_errors, inertia_grid
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.physics import (
    ExcitationTrajectory,
    QuadrotorParams,
    dataset_arrays,
    simulate_dataset,
)
from problems.quadrotor.problem import QuadrotorProblem

#: The held-out sum of sines (rows phi, theta, psi): frequencies and phases of no training flight.
TEST_SINES = {
    "amplitudes": ((0.25, 0.15), (0.22, 0.18), (0.3, 0.1)),
    "frequencies": ((0.23, 0.61), (0.37, 0.83), (0.11, 0.29)),
    "phases": ((0.4, 1.9), (2.2, 0.7), (1.1, 3.0)),
}
#: The validation sum of sines, for comparing design settings without the test flights.
VALIDATION_SINES = {
    "amplitudes": ((0.2, 0.2), (0.25, 0.15), (0.2, 0.2)),
    "frequencies": ((0.19, 0.67), (0.29, 0.89), (0.13, 0.41)),
    "phases": ((1.3, 0.2), (0.5, 2.6), (2.9, 1.7)),
}
#: Held-out flight sets: (sum of sines, flat-output trajectory whose path is the paper's).
HELD_OUT = {"test": (TEST_SINES, "paper"), "validation": (VALIDATION_SINES, "rest-to-rest")}
#: ``--train`` choices -> training flight names.
TRAINING = {
    "designed": "designed",
    "default": "default sines",
    "flyable-default": "flyable default",
    "slow-flyable-default": "slow flyable default",
    "paper": "paper",
}
TORQUES = ["tau_phi", "tau_theta", "tau_psi"]


class _Flight(NamedTuple):
    """What the methods of :mod:`benchmarks.bench_generalisation` read of a case: its name."""

    name: str


def uniform_smooth(train: pd.DataFrame, case: _Flight, generations: int, seed: int):
    """Uniform partitions, the generalising method's regularised fit (strength by hold-out)."""
    problem = QuadrotorProblem.generalising(train, source=case.name)
    genes = uniform_genes(problem.split_data.full.n_partitions, problem.memberships)
    return problem.model_of(genes)[0]


#: Identification methods: uniform partitions with plain or regularised least squares, and the
#: generalising method's GA (``experiments.identify``'s default), as the generalisation
#: benchmark runs them.
METHODS = {
    "uniform+LS": uniform_least_squares,
    "uniform+smooth": uniform_smooth,
    "generalising": generalising_method,
}


#: ``--distribution`` methods: the default identification's model class.
CLASS_METHODS = {
    "bspline-ls": bspline_least_squares,
    "smooth": smooth_method,
    "smooth-ga": smooth_ga_method,
    "greybox": greybox_method,  # identify's default since issue 29
    "rigid-body": rigid_body_method,
}
#: ``--criterion`` -> (objectives, the member chosen, model class) of the design run, tried in
#: this order (issue 27): the expected prediction error at the noise on flights drawn with
#: ``DESIGN_SEED`` in the class search's class (``"smooth"``), the D-criterion over the
#: admissible box, and (after the grey-box became ``identify``'s default) the grey-box's
#: expected prediction error (:mod:`problems.excitation.greybox_error`).
CRITERIA = {
    "expected-error": (("prediction", "d-optimal"), "prediction", "smooth"),
    "d-optimal": (("d-optimal",), "d-optimal", "smooth"),
    "greybox-error": (("prediction", "d-optimal"), "prediction", "greybox"),
}


def _sines(shape: dict, limits: ExcitationLimits, slow: float = 1.0) -> SineExcitation:
    return SineExcitation(
        np.array(shape["amplitudes"]),
        np.array(shape["frequencies"]) / slow,
        np.array(shape["phases"]),
        limits.duration,
        limits.dt,
    )


def held_out_flights(
    kind: str, limits: ExcitationLimits, vehicle: Vehicle
) -> dict[str, pd.DataFrame]:
    """``{name: exact data set}`` of the ``kind`` (``"test"`` or ``"validation"``) flights."""
    shape, path = HELD_OUT[kind]
    flights = {}
    for name, slow in (("sines", 1.0), ("slow sines", 2.0)):
        sines = _sines(shape, limits, slow)
        factor = flyable_scale(sines, vehicle, max_angle=limits.max_angle)
        flights[name] = excitation_dataset(scaled(sines, factor), vehicle.params)
        flights[name].attrs["amplitude factor"] = factor
    duration = shortest_flyable_duration(path, vehicle, limits.dt, start=limits.duration)
    flights[path] = simulate_dataset(path, dt=limits.dt, duration=duration, params=vehicle.params)
    return flights


def write_held_out(kind: str, out: Path, limits: ExcitationLimits, vehicle: Vehicle) -> list[Path]:
    """Write the ``kind`` held-out flights as data sets ``out/<kind>-<name>.parquet``."""
    from problems.quadrotor.physics import save_dataset

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, df in held_out_flights(kind, limits, vehicle).items():
        paths.append(save_dataset(df, out / f"{kind}-{name.replace(' ', '-')}.parquet"))
        print(paths[-1])
    return paths


def representative_flights(limits: ExcitationLimits, vehicle: Vehicle) -> RepresentativeFlights:
    """The validation flights as the prediction criterion's representative flights."""
    motions = {}
    for name, df in held_out_flights("validation", limits, vehicle).items():
        _, q, dq, ddq, _ = dataset_arrays(df)
        motions[name] = (q, dq, ddq)
    return RepresentativeFlights.from_arrays(motions)


def design_problem(
    objective: str, limits: ExcitationLimits, vehicle: Vehicle, noise: float = 0.0
) -> ExcitationProblem:
    """The design run's problem: the D-criterion and the condition number (the command's
    default), or the prediction error on the validation flights (expected under ``noise``, a
    fraction of the candidate's torque RMS) and the condition number."""
    if objective == "d-optimal":
        return ExcitationProblem(limits, vehicle)
    return ExcitationProblem(
        limits,
        vehicle,
        ("prediction", "condition"),
        representative=representative_flights(limits, vehicle),
        noise=noise,
    )


def _designed_flights(paths, limits: ExcitationLimits, params) -> dict[str, pd.DataFrame]:
    """``{name: exact data set}`` of the ``--params`` files (their duration and dt checked)."""
    exact = {}
    for path in paths:
        designed = load_excitation(path)
        if (designed.duration, designed.dt) != (limits.duration, limits.dt):
            raise SystemExit(
                f"{path}: duration {designed.duration:g} s, dt {designed.dt:g} s; the "
                f"benchmark uses --duration {limits.duration:g} --dt {limits.dt:g}"
            )
        name = "designed" if len(paths) == 1 else f"designed:{Path(path).parent.name}"
        exact[name] = excitation_dataset(designed, params)
    return exact


def training_flights(args: argparse.Namespace, limits: ExcitationLimits, vehicle: Vehicle):
    """``{name: exact data set}`` of the training flights (and the design's search time)."""
    params = vehicle.params
    exact: dict[str, pd.DataFrame] = {}
    seconds = 0.0
    if "designed" in args.train:
        if args.params:
            exact.update(_designed_flights(args.params, limits, params))
        else:
            start = time.perf_counter()
            problem = design_problem(args.design_objective, limits, vehicle, args.design_noise)
            result = evo.run(
                problem=problem,
                config=preset("general-v1"),  # docs/excitation.md's designs
                termination=Termination(generations=args.design_generations),
                seed=args.design_seed,
            )
            design = choose_design(problem, result, args.design_objective)
            seconds = time.perf_counter() - start
            exact["designed"] = excitation_dataset(design.excitation, params)
    default = ExcitationTrajectory(duration=limits.duration)
    default_shape = {
        "amplitudes": default.amplitudes,
        "frequencies": default.frequencies,
        "phases": default.phases,
    }
    if "default" in args.train:
        exact["default sines"] = excitation_dataset(_sines(default_shape, limits), params)
    for key, slow in (("flyable-default", 1.0), ("slow-flyable-default", 2.0)):
        if key in args.train:
            sines = _sines(default_shape, limits, slow)
            factor = flyable_scale(sines, vehicle, max_angle=limits.max_angle)
            exact[TRAINING[key]] = excitation_dataset(scaled(sines, factor), params)
            exact[TRAINING[key]].attrs["amplitude factor"] = factor
    if "paper" in args.train:
        exact["paper"] = simulate_dataset(
            "paper", dt=limits.dt, duration=limits.duration, params=params
        )
    return exact, seconds


def class_design(
    criterion: str,
    limits: ExcitationLimits,
    vehicle: Vehicle,
    noise: float,
    generations: int,
    seed: int,
):
    """The design of ``criterion`` (:data:`CRITERIA`) in its model class, by the engine preset
    ``general-v1``; returns the excitation and the search time."""
    objectives, select, model_class = CRITERIA[criterion]
    representative = design_representatives(vehicle=vehicle) if "prediction" in objectives else None
    problem = ExcitationProblem(
        limits,
        vehicle,
        objectives,
        representative=representative,
        noise=noise if representative is not None else 0.0,
        model_class=model_class,
        score_infeasible=False,
    )
    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=preset("general-v1"),
        termination=Termination(generations=generations),
        seed=seed,
    )
    return choose_design(problem, result, select).excitation, time.perf_counter() - start


def distribution_training(args, limits: ExcitationLimits, vehicle: Vehicle):
    """``{name: exact data set}``: the design(s) and the flyable baselines; the search time."""
    exact, seconds = {}, 0.0
    if args.params:
        exact.update(_designed_flights(args.params, limits, vehicle.params))
    else:
        excitation, seconds = class_design(
            args.criterion, limits, vehicle, args.noise, args.design_generations, args.design_seed
        )
        exact["designed"] = excitation_dataset(excitation, vehicle.params)
    for name, b in flyable_baselines(limits, vehicle).items():
        exact[name] = motion_dataset(b.t, b.q, b.dq, b.ddq, vehicle)
        exact[name].attrs["amplitude factor"] = b.factor
    return exact, seconds


def _fitted(exact: dict, args, seed: int, methods: dict, names: list[str]):
    """Yield ``(training flight, method, noisy training set, model, fit seconds)`` for every
    training flight of ``exact`` with ``seed``'s noise and every method of ``names``."""
    for name, df in exact.items():
        train = with_noise(df, args.noise, seed)
        for method in names:
            start = time.perf_counter()
            model = methods[method](train, _Flight(name), args.generations, seed)
            yield name, method, train, model, time.perf_counter() - start


def run_distribution(args, limits: ExcitationLimits, vehicle: Vehicle) -> pd.DataFrame:
    """Issue 27's comparison (module docstring); prints it and returns one row per (seed,
    training flight, method, test flight)."""
    tests = draw_flights(args.test_flights, TEST_SEED, vehicle, limits)
    exact, seconds = distribution_training(args, limits, vehicle)
    print(
        f"{len(tests)} test flights (TEST_SEED {TEST_SEED}); design search {seconds:.0f} s; "
        f"training torque noise {100 * args.noise:g} % of each flight's RMS, seeds "
        f"{', '.join(map(str, args.seed))}; training flights:"
    )
    for name, df in exact.items():
        print(_describe(name, df, vehicle))
    test_data = [(f.name, *dataset_arrays(f.dataset(vehicle))[1:]) for f in tests]
    rows = []
    for seed in args.seed:
        for name, method, train, model, seconds in _fitted(
            exact, args, seed, CLASS_METHODS, args.class_methods
        ):
            _, q, dq, ddq, tau = dataset_arrays(train)  # the noisy torques it was fitted on
            fit = np.linalg.norm(np.asarray(model.torque(q, dq, ddq)) - tau)
            train_error = 100 * float(fit / np.linalg.norm(tau))
            for flight, q, dq, ddq, tau in test_data:
                error = np.linalg.norm(np.asarray(model.torque(q, dq, ddq)) - tau)
                rows.append(
                    {
                        "seed": seed,
                        "training": name,
                        "method": method,
                        "flight": flight,
                        "error": 100 * float(error / np.linalg.norm(tau)),
                        "train error": train_error,
                        "s": seconds,
                    }
                )
        print(f"seed {seed} done", flush=True)
    table = pd.DataFrame(rows)
    print(distribution_summary(table, args.class_methods))
    return table


def distribution_summary(table: pd.DataFrame, methods: list[str]) -> str:
    """The markdown table: per method and design, each baseline's median, the design's, their
    ratio, the Wilcoxon p-value and the share of flights won."""
    train = table.groupby(["method", "training"])["train error"].median().unstack()
    lines = [
        "training error % (median over the seeds, noisy training torques):",
        train.to_string(float_format=lambda v: f"{v:.3g}"),
        "",
        "| method | design | baseline | baseline median % | design median % | ratio | "
        "Wilcoxon p | design wins |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method in methods:
        errors = per_flight_errors(table, method)
        designs = [c for c in errors.columns if c.startswith("designed")]
        for design in designs:
            for baseline in (c for c in errors.columns if not c.startswith("designed")):
                c = paired_comparison(errors[design].to_numpy(), errors[baseline].to_numpy())
                lines.append(
                    f"| {method} | {design} | {baseline} | {c.baseline_median:.3g} | "
                    f"{c.design_median:.3g} | {c.ratio:.2f} | {c.p_value:.2g} | "
                    f"{round(c.wins * c.n)}/{c.n} |"
                )
    return "\n".join(lines)


def with_noise(df: pd.DataFrame, fraction: float, seed: int) -> pd.DataFrame:
    """Gaussian noise of ``fraction`` times the flight's own torque RMS on its torques."""
    if fraction == 0:
        return df
    tau = df[TORQUES].to_numpy()
    rms = float(np.sqrt(np.mean(tau**2)))
    noisy = df.copy()
    noisy[TORQUES] = tau + np.random.default_rng(seed).normal(0.0, fraction * rms, tau.shape)
    noisy.attrs = dict(df.attrs)
    return noisy


def joined(flights: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The flights one after another as one data set (each shifted to start 1 s after the last)."""
    parts, start = [], 0.0
    for df in flights.values():
        part = df.copy()
        part["t"] = part["t"] - part["t"].iloc[0] + start
        start = float(part["t"].iloc[-1]) + 1.0
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _describe(name: str, df: pd.DataFrame, vehicle: Vehicle) -> str:
    _, q, dq, ddq, tau = dataset_arrays(df)
    rotors = flyability(q, dq, ddq, vehicle.params, vehicle.mixer, vehicle.max_rotor_speed)
    factor = df.attrs.get("amplitude factor")
    return (
        f"  {name}: {float(df['t'].iloc[-1]):g} s, {len(df)} samples, flyable "
        f"{100 * rotors.fraction:.1f} %, max |phi|, |theta|, |psi| "
        f"{', '.join(f'{v:.2f}' for v in np.abs(q).max(axis=0))} rad, max |rates| "
        f"{', '.join(f'{v:.2f}' for v in np.abs(dq).max(axis=0))} rad/s, torque RMS "
        f"{', '.join(f'{v:.2f}' for v in np.sqrt(np.mean(tau**2, axis=0)))} N m"
        + ("" if factor is None else f" (amplitudes x {factor:.2f})")
    )


def _held_out_errors(model, flights: dict[str, pd.DataFrame]) -> dict[str, float]:
    errors, squares, norms = {}, 0.0, 0.0
    for name, df in flights.items():
        _, q, dq, ddq, tau = dataset_arrays(df)
        error = np.asarray(model.torque(q, dq, ddq)) - tau
        errors[f"{name} %"] = 100 * float(np.linalg.norm(error) / np.linalg.norm(tau))
        squares += float(np.sum(error**2))
        norms += float(np.sum(tau**2))
    errors["held-out %"] = 100 * (squares / norms) ** 0.5
    return errors


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--dt", type=float, default=0.02)
    p.add_argument("--generations", type=int, default=5, help="of the generalising GA")
    p.add_argument("--design-generations", type=int, default=60)
    p.add_argument("--design-seed", type=int, default=0, help="of the design run (no --params)")
    p.add_argument(
        "--design-objective",
        choices=("d-optimal", "prediction"),
        default="d-optimal",
        help="the design run's (no --params): the D-criterion (with the condition number), or "
        "the prediction error on the validation flights (with the condition number; "
        "problems.excitation.prediction), which then cannot be --held-out",
    )
    p.add_argument(
        "--design-noise",
        type=non_negative_float,
        default=0.0,
        help="with --design-objective prediction: the torque noise (fraction of a flight's "
        "torque RMS) its expected prediction error is computed under; 0 (default): the bias "
        "alone. The benchmark's --noise is the natural value",
    )
    p.add_argument(
        "--seed",
        type=int,
        nargs="+",
        default=[0],
        help="seeds of the training noise and the identification GAs, one comparison each",
    )
    p.add_argument(
        "--params", nargs="+", default=None, help="designed excitation.json files instead of a run"
    )
    p.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="std of the torque noise of every training flight as a fraction of its own torque "
        "RMS (0.01 = 1 %%, the identification cases' convention); held-out flights stay exact",
    )
    p.add_argument("--held-out", choices=sorted(HELD_OUT), default="test")
    p.add_argument(
        "--write-held-out",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the --held-out flights as data sets DIR/<kind>-<name>.parquet and stop (e.g. "
        "the validation flights, for experiments.design_excitation --representative)",
    )
    p.add_argument(
        "--train",
        nargs="+",
        choices=list(TRAINING),
        default=list(TRAINING),
        help="training flights",
    )
    p.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    p.add_argument("--csv", default=None, help="also write the result rows to this CSV file")
    g = p.add_argument_group("issue 27: the test-flight distribution")
    g.add_argument(
        "--distribution",
        action="store_true",
        help="judge on the test-flight distribution against the flyable baselines",
    )
    g.add_argument(
        "--criterion",
        choices=list(CRITERIA),
        default="expected-error",
        help="the design's criterion and its model class (no --params)",
    )
    g.add_argument(
        "--class-methods",
        nargs="+",
        choices=list(CLASS_METHODS),
        default=list(CLASS_METHODS),
        help="identification methods of the default model class",
    )
    g.add_argument("--test-flights", type=int, default=N_TEST_FLIGHTS)
    return p


def _flight_row(name: str, df: pd.DataFrame, limits: ExcitationLimits, vehicle: Vehicle) -> dict:
    t, q, dq, ddq, tau = dataset_arrays(df)
    rate = df.attrs.get("simulation", {}).get("options", {}).get("yaw_rate", 0.0)
    ramp = rate * (t - t[0]) if rate else None  # psi's ramp is not bound by max_yaw
    box = assess_motion(q, dq, ddq, limits, vehicle, normalisation="box", yaw_ramp=ramp)
    own = assess_motion(q, dq, ddq, limits, vehicle, normalisation="data", yaw_ramp=ramp)
    return {
        "flight": name,
        "D box": box.information.d_criterion,
        "D box at noise": box.information.d_criterion + 2 * np.log(np.sqrt(np.mean(tau**2))),
        "rank box": f"{box.information.rank}/{box.information.n_linear}",
        "cond box": 10.0**box.information.log10_cond,
        "rank own": f"{own.information.rank}/{own.information.n_linear}",
        "cond own": 10.0**own.information.log10_cond,
        "flyable %": 100 * box.flyable_fraction,
        "violation": box.violation,
    }


def _print(table: pd.DataFrame) -> None:
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(table.to_string(float_format=lambda v: f"{v:.3g}"), flush=True)


def _summary(table: pd.DataFrame, methods: list[str]) -> None:
    """Per method: held-out % by seed and flight, medians, and each design's wins per baseline."""
    held = table.pivot_table(index=["method", "seed"], columns="flight", values="held-out %")
    designs = [n for n in held.columns if n.startswith("designed")]
    baselines = [n for n in held.columns if not n.startswith("designed")]
    for method in methods:
        by_seed = held.loc[method]
        print(f"{method}: held-out % per seed (median last)")
        _print(pd.concat([by_seed, by_seed.median().to_frame("median").T]))
        for name in designs:
            wins = ", ".join(
                f"{b} {int((by_seed[name] < by_seed[b]).sum())}/{len(by_seed)}" for b in baselines
            )
            print(f"  {name} better than: {wins}")


def main() -> None:
    args = _parser().parse_args()
    if args.design_noise and args.design_objective != "prediction":
        raise SystemExit("--design-noise is only used by --design-objective prediction")
    if args.design_objective == "prediction" and args.held_out == "validation":
        raise SystemExit(
            "--design-objective prediction designs for the validation flights: judge it on "
            "--held-out test"
        )
    limits = ExcitationLimits(duration=args.duration, dt=args.dt)
    vehicle = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    if args.distribution:
        with threadpool_limits(1):
            table = run_distribution(args, limits, vehicle)
        if args.csv:
            from experiments._results import atomic_write_text

            table.insert(1, "noise", args.noise)
            atomic_write_text(table.to_csv(index=False), args.csv)
        return
    if args.write_held_out is not None:
        if args.write_held_out.exists() and not args.write_held_out.is_dir():
            raise SystemExit(
                f"--write-held-out {args.write_held_out}: exists and is not a directory"
            )
        write_held_out(args.held_out, args.write_held_out, limits, vehicle)
        return
    with threadpool_limits(1):
        exact, design_seconds = training_flights(args, limits, vehicle)
        held_out = held_out_flights(args.held_out, limits, vehicle)
        grid = inertia_grid(joined(held_out))
        print(
            f"{limits.duration:g} s, dt {limits.dt:g} s ({limits.times().shape[0]} samples); "
            f"design search {design_seconds:.0f} s; training torque noise "
            f"{100 * args.noise:g} % of each flight's RMS, seeds "
            f"{', '.join(map(str, args.seed))}; {args.held_out} flights:"
        )
        for name, df in held_out.items():
            print(_describe(name, df, vehicle))
        print("training flights:")
        for name, df in exact.items():
            print(_describe(name, df, vehicle))
        _print(pd.DataFrame([_flight_row(n, df, limits, vehicle) for n, df in exact.items()]))
        results = []
        for seed in args.seed:
            for name, method, _, model, seconds in _fitted(
                exact, args, seed, METHODS, args.methods
            ):
                inertia = inertia_errors(model, vehicle.params, grid)
                results.append(
                    {
                        "seed": seed,
                        "flight": name,
                        "method": method,
                        **_held_out_errors(model, held_out),
                        "D err %": 100 * inertia.worst_scaled,
                        "worst": inertia.worst_entry,
                        "s": seconds,
                    }
                )
            print(f"seed {seed}:")
            _print(pd.DataFrame([r for r in results if r["seed"] == seed]).set_index("seed"))
    table = pd.DataFrame(results)
    _summary(table, args.methods)
    if args.csv:
        from experiments._results import atomic_write_text

        table.insert(1, "noise", args.noise)
        table.insert(2, "held_out", args.held_out)
        atomic_write_text(table.to_csv(index=False), args.csv)


if __name__ == "__main__":
    main()
