"""Derivative estimation chosen from the data against hand-tuning on the test window (issue 13).

For a flight-log case of :mod:`problems.quadrotor.cases` (default ``unequal-sines-angles``: 200 Hz,
1 mrad attitude noise, 1 % torque noise, exact test window), every Savitzky-Golay setting of a
grid (and the GCV smoothing spline) turns the log into a data set; each is scored by

* its *test-window* relative RMS torque error with uniform partitions and the
  smoothness-regularised least squares (the hand-tuning, which looks at the test data), and
* the cross-validated held-out error on the training data that ``--derivatives auto`` uses
  (which never sees the test data).

Then the GA of the generalising method (``--generations``) is run on the setting the automatic
choice takes and on the best hand-tuned setting, and their test errors are compared: the ratio
auto / hand-tuned is the issue's acceptance measure (<= 1.3).

Run: ``python -m benchmarks.bench_derivatives [--case unequal-sines-angles] [--generations 10]
[--no-ga]``.
"""

from __future__ import annotations

import argparse
import time

from threadpoolctl import threadpool_limits

from benchmarks.bench_generalisation import generalising_method
from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.cases import get_case
from problems.quadrotor.derivative_choice import choose_derivatives, prepare_log
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.physics import DerivativeSettings
from problems.quadrotor.problem import QuadrotorProblem

MAX_SAMPLES = 500
GRID = [
    DerivativeSettings("savgol", window=w, order=o)
    for o in (3, 5, 7, 9)
    for w in (21, 41, 81, 121, 161, 201, 241, 321)
    if o < w
] + [DerivativeSettings("spline")]


def uniform_test_error(dataset, test) -> float:
    """Test error of uniform partitions with the regularised LS fitted on ``dataset``."""
    problem = QuadrotorProblem.generalising(dataset, refine=False)
    genes = uniform_genes(problem.data.n_partitions, problem.memberships)
    model, _ = problem.model_of(genes)
    return torque_errors(model, test).relative_rms


def ga_test_error(dataset, test, case, generations: int, seed: int) -> float:
    """Test error of the generalising method's GA run on ``dataset`` (as experiments.identify)."""
    return torque_errors(generalising_method(dataset, case, generations, seed), test).relative_rms


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="unequal-sines-angles", help="a flight-log case")
    ap.add_argument("--generations", type=int, default=10, help="GA generations")
    ap.add_argument("--seed", type=int, default=0, help="GA seed")
    ap.add_argument("--no-ga", action="store_true", help="the grid only")
    args = ap.parse_args(argv)
    case = get_case(args.case)
    if not case.log_form:
        ap.error(f"--case {args.case} is not a flight-log case (no angle noise)")
    log = case.training_log()
    _, test = case.datasets()
    with threadpool_limits(1):
        start = time.perf_counter()
        choice = choose_derivatives(log, max_samples=MAX_SAMPLES, candidates=GRID)
        choose_seconds = time.perf_counter() - start
        rows = []
        for setting in GRID:
            dataset, _, _ = prepare_log(log, setting, max_samples=MAX_SAMPLES)
            rows.append((setting, uniform_test_error(dataset, test), choice.scores[setting.spec()]))
        print(
            f"case {case.name}: {len(log)} log samples; choice over {len(GRID)} settings "
            f"took {choose_seconds:.1f} s\n"
        )
        print("| setting | test % (uniform, hand-tuning) | held-out CV % (auto's score) |")
        print("|---|---|---|")
        for setting, test_err, cv in rows:
            mark = " (auto)" if setting == choice.settings else ""
            print(f"| {setting.spec()}{mark} | {100 * test_err:.3g} | {100 * cv:.3g} |")
        savgol = [r for r in rows if r[0].method == "savgol"]
        best = min(savgol, key=lambda r: r[1])
        auto_row = next(r for r in rows if r[0] == choice.settings)
        print(
            f"\nbest hand-tuned Savitzky-Golay: {best[0].spec()} {100 * best[1]:.3g} %; auto: "
            f"{choice.settings.spec()} {100 * auto_row[1]:.3g} % (ratio {auto_row[1] / best[1]:.3g})"
        )
        if args.no_ga:
            return
        errors = {}
        for label, setting in (("auto", choice.settings), ("hand-tuned", best[0])):
            dataset, _, _ = prepare_log(log, setting, max_samples=MAX_SAMPLES)
            start = time.perf_counter()
            errors[label] = ga_test_error(dataset, test, case, args.generations, args.seed)
            print(
                f"GA {args.generations} generations, {label} ({setting.spec()}): test "
                f"{100 * errors[label]:.3g} % ({time.perf_counter() - start:.0f} s)",
                flush=True,
            )
        print(f"auto / hand-tuned (GA): {errors['auto'] / errors['hand-tuned']:.3g}")


if __name__ == "__main__":
    main()
