"""Does a designed excitation identify better? Designed vs default sum of sines vs paper (issue 15).

Three training flights of the same duration and samples (default 10 s at dt = 0.02 s, 501
samples), flown by the same vehicle (inertias 0.5 / 0.7 / 0.9 kg m^2, the default mixer):

* ``designed``: the excitation designed by :func:`problems.excitation.search.design_excitation`
  (or read from ``--params``, a file written by ``experiments.design_excitation``);
* ``default sines``: the default sum of sines of ``experiments.simulate --trajectory
  excitation``;
* ``paper``: the paper's flat-output flight, rescaled to the same duration.

For each: rank and condition number of ``A`` at the reference partitions (uniform, 5
memberships), over the admissible angle box (the design's criterion) and over the flight's own
range (what the identification sees); the fraction of samples the rotors can fly; and the
errors of models identified on it, all tested on the same held-out flight (another sum of
sines, inside the box, noise-free; the training torques carry ``--noise``, a fraction of each flight's torque RMS): the relative RMS torque error and the worst entry of
``|D(q) - J(q)|`` in % of max |J| on the test flight's (phi, theta) support. Identification
methods: uniform partitions with plain least squares (``uniform+LS``), uniform partitions with
the generalising method's regularised fit (``uniform+smooth``), and the generalising method's
GA (``generalising``, ``--generations``).

Run: ``python -m benchmarks.bench_excitation [--generations 5] [--design-generations 30]
[--params results/excitation/excitation.json]``.
"""

from __future__ import annotations

import argparse
import time
from typing import NamedTuple

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

from benchmarks.bench_generalisation import generalising_method, uniform_least_squares
from evo.config import Termination, preset
from problems.excitation.assessment import Vehicle, assess_motion
from problems.excitation.dataset import excitation_dataset
from problems.excitation.design import ExcitationLimits
from problems.excitation.document import load_excitation
from problems.excitation.problem import ExcitationProblem
from problems.excitation.search import design_excitation
from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
from problems.quadrotor.data import dataset_arrays, simulate_dataset
from problems.quadrotor.generalising import evaluate_generalising, refit_model
from problems.quadrotor.identify import uniform_genes
from problems.quadrotor.model import QuadrotorParams
from problems.quadrotor.problem import QuadrotorProblem

#: The held-out test flight: a sum of sines on other frequencies and phases, inside the box.
TEST_FLIGHT = {
    "amplitudes": ((0.25, 0.15), (0.22, 0.18), (0.3, 0.1)),
    "frequencies": ((0.23, 0.61), (0.37, 0.83), (0.11, 0.29)),
    "phases": ((0.4, 1.9), (2.2, 0.7), (1.1, 3.0)),
}


class _Flight(NamedTuple):
    """What the methods of :mod:`benchmarks.bench_generalisation` read of a case: its name."""

    name: str


def uniform_smooth(train: pd.DataFrame, case: _Flight, generations: int, seed: int):
    """Uniform partitions, the generalising method's regularised fit (strength by hold-out)."""
    problem = QuadrotorProblem.generalising(train, source=case.name)
    genes = uniform_genes(problem.split_data.full.n_partitions, problem.memberships)
    chosen = evaluate_generalising(genes, problem.split_data, refine=False)
    return refit_model(genes, problem.split_data, chosen.regularisation)


#: Identification methods: uniform partitions with plain or regularised least squares, and the
#: generalising method's GA (``experiments.identify``'s default), as the generalisation
#: benchmark runs them.
METHODS = {
    "uniform+LS": uniform_least_squares,
    "uniform+smooth": uniform_smooth,
    "generalising": generalising_method,
}


def training_flights(args: argparse.Namespace, limits: ExcitationLimits, vehicle: Vehicle):
    """``{name: data set}`` of the three training flights (and the design's search time)."""
    if args.params:
        designed = load_excitation(args.params)
        if (designed.duration, designed.dt) != (limits.duration, limits.dt):
            raise SystemExit(
                f"{args.params}: duration {designed.duration:g} s, dt {designed.dt:g} s; the "
                f"benchmark uses --duration {limits.duration:g} --dt {limits.dt:g}"
            )
        seconds = 0.0
    else:
        start = time.perf_counter()
        design = design_excitation(
            ExcitationProblem(limits, vehicle),
            config=preset("general"),
            termination=Termination(generations=args.design_generations),
            seed=args.seed,
        )
        seconds = time.perf_counter() - start
        designed = design.excitation
    params = vehicle.params
    exact = {
        "designed": excitation_dataset(designed, params),
        "default sines": simulate_dataset(
            "excitation", dt=limits.dt, duration=limits.duration, params=params
        ),
        "paper": simulate_dataset("paper", dt=limits.dt, duration=limits.duration, params=params),
    }
    return {name: _with_noise(df, args.noise, args.seed) for name, df in exact.items()}, seconds


def _with_noise(df: pd.DataFrame, fraction: float, seed: int) -> pd.DataFrame:
    """Gaussian noise of ``fraction`` times the flight's own torque RMS on its torques."""
    if fraction == 0:
        return df
    columns = ["tau_phi", "tau_theta", "tau_psi"]
    tau = df[columns].to_numpy()
    rms = float(np.sqrt(np.mean(tau**2)))
    noisy = df.copy()
    noisy[columns] = tau + np.random.default_rng(seed).normal(0.0, fraction * rms, tau.shape)
    noisy.attrs = dict(df.attrs)
    return noisy


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--dt", type=float, default=0.02)
    p.add_argument("--generations", type=int, default=5, help="of the generalising GA")
    p.add_argument("--design-generations", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--params", default=None, help="a designed excitation.json instead of a run")
    p.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="std of the torque noise of every training flight as a fraction of its own torque "
        "RMS (0.01 = 1 %%, the identification cases' convention); the test flight stays exact",
    )
    args = p.parse_args()
    limits = ExcitationLimits(duration=args.duration, dt=args.dt)
    vehicle = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    with threadpool_limits(1):
        flights, design_seconds = training_flights(args, limits, vehicle)
        test = simulate_dataset(
            "excitation",
            dt=limits.dt,
            duration=limits.duration,
            params=vehicle.params,
            **TEST_FLIGHT,
        )
        grid = inertia_grid(test)
        print(
            f"{limits.duration:g} s, dt {limits.dt:g} s ({len(test)} samples); design search "
            f"{design_seconds:.0f} s; training torque noise {100 * args.noise:g} % of each flight's RMS; test flight: sum of sines, |phi| <= "
            f"{np.abs(test['phi']).max():.2f}, |theta| <= {np.abs(test['theta']).max():.2f} rad"
        )
        rows = []
        for name, train in flights.items():
            _, q, dq, ddq, _ = dataset_arrays(train)
            box = assess_motion(q, dq, ddq, limits, vehicle, normalisation="box")
            own = assess_motion(q, dq, ddq, limits, vehicle, normalisation="data")
            row = {
                "flight": name,
                "rank box": f"{box.information.rank}/{box.information.n_linear}",
                "cond box": 10.0**box.information.log10_cond,
                "rank own": f"{own.information.rank}/{own.information.n_linear}",
                "cond own": 10.0**own.information.log10_cond,
                "flyable %": 100 * box.flyable_fraction,
                "violation": box.violation,
            }
            for method, fit in METHODS.items():
                start = time.perf_counter()
                model = fit(train, _Flight(name), args.generations, args.seed)
                row[f"{method} test %"] = 100 * torque_errors(model, test).relative_rms
                row[f"{method} D err %"] = (
                    100 * inertia_errors(model, vehicle.params, grid).worst_scaled
                )
                row[f"{method} s"] = time.perf_counter() - start
            rows.append(row)
            print(f"  {name}: done", flush=True)
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    d, s = rows[0], rows[1]
    print(
        f"designed vs default sines: cond (box) {s['cond box'] / d['cond box']:.3g}x lower, "
        f"cond (own range) {s['cond own'] / d['cond own']:.3g}x lower; test error ratio "
        + ", ".join(f"{m} {d[f'{m} test %'] / s[f'{m} test %']:.3g}" for m in METHODS)
    )


if __name__ == "__main__":
    main()
