"""Cost of one chromosome evaluation (Nemes 2016, section 6, steps 1-7) against its floors.

On the paper's training data (paper trajectory, paper inertias) at each sample spacing, times,
side by side and as ratios, with single-threaded BLAS (as in the evaluation backends):

* ``lstsq``: one bare ``numpy.linalg.lstsq`` of a prebuilt A (the floor);
* ``eval-LS``: steps 1-4 only (assembly + SVD least squares, no refinement);
* ``eval-K`` / ``eval-GP``: a full evaluation (assembly + LS + variable-projection refinement
  with the analytic Kaufman / Golub-Pereyra Jacobian + the final re-solve at the rounded genes);
* ``naive``: the same refinement with ``least_squares``' finite-difference Jacobian of the
  projected residual, which re-solves the linear least squares at every call;

each averaged over the same start chromosomes (uniform partitions, the paper's printed
chromosome and random ones from a fixed seed), with the geometric mean of the final mean square
error and the mean of the maximum absolute torque error. Every refinement gets the same
``max_nfev`` (``least_squares`` does not count finite-difference calls), so the analytic and
naive refinements take the same number of iterations.

Run: ``python -m benchmarks.bench_evaluation [--dts 0.01 0.001] [--max-nfev 5] [--random 2]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from problems.quadrotor.data import simulate_dataset
from problems.quadrotor.fuzzy import breakpoints
from problems.quadrotor.identify import (
    TrainingData,
    decode_genes,
    evaluate_chromosome,
    uniform_genes,
)

PAPER_GENES = np.array([
    61029, 8550, 10175, 18348, 6668, 22470, 11993, 57404, 608, 18024, 25310, 39946,
    26698, 53573, 39807, 47476, 1909, 46, 52007, 47288, 3712, 920, 50956, 5174,
])  # fmt: skip


def _lstsq_floor(
    data: TrainingData, starts: list[np.ndarray], repeats: int
) -> tuple[float, float, float]:
    """Best-of time of one bare lstsq per start (averaged), and its mse / max error."""
    times, mses, maxes = [], [], []
    for g in starts:
        A = data.regression.matrix([breakpoints(a) for a in decode_genes(g)])
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            c = np.linalg.lstsq(A, data.y, rcond=None)[0]
            best = min(best, time.perf_counter() - t0)
        r = data.y - A @ c
        times.append(best)
        mses.append(float(np.mean(r * r)))
        maxes.append(float(np.abs(r).max()))
    return float(np.mean(times)), float(np.exp(np.mean(np.log(mses)))), float(np.mean(maxes))


def _evaluate(data, starts, repeats, **kw) -> tuple[float, float, float, float]:
    times, mses, maxes, start = [], [], [], []
    for g in starts:
        best, ev = np.inf, None
        for _ in range(repeats):
            t0 = time.perf_counter()
            ev = evaluate_chromosome(g, data, **kw)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
        mses.append(ev.objectives[0])
        maxes.append(ev.objectives[1])
        start.append(ev.start_objectives[0])
    gm = float(np.exp(np.mean(np.log(mses))))
    return float(np.mean(times)), gm, float(np.mean(maxes)), float(np.exp(np.mean(np.log(start))))


def run(dt: float, max_nfev: int, n_random: int, repeats: int, naive_repeats: int) -> dict:
    data = TrainingData.from_dataset(simulate_dataset("paper", dt=dt))
    rng = np.random.default_rng(2016)
    starts = [uniform_genes(), PAPER_GENES] + [
        rng.integers(1, 1 << 16, 24) for _ in range(n_random)
    ]
    rows = {"lstsq": _lstsq_floor(data, starts, repeats)}
    rows["eval-LS"] = _evaluate(data, starts, repeats, refine=False)[:3]
    for name, jac, reps in [
        ("eval-K", "kaufman", repeats),
        ("eval-GP", "golub-pereyra", repeats),
        ("naive", "2-point", naive_repeats),
    ]:
        out = _evaluate(data, starts, reps, max_nfev=max_nfev, jacobian=jac)
        rows[name] = out[:3]
        start_mse = out[3]
    return {
        "dt": dt,
        "n": data.regression.n_samples,
        "shape": (3 * data.regression.n_samples, data.regression.n_linear),
        "rows": rows,
        "start_mse": start_mse,
        "n_starts": len(starts),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dts", type=float, nargs="+", default=[0.01, 0.001])
    ap.add_argument("--max-nfev", type=int, default=5)
    ap.add_argument("--random", type=int, default=2, help="random start chromosomes")
    ap.add_argument("--repeats", type=int, default=3, help="best-of repeats (analytic, lstsq)")
    ap.add_argument("--naive-repeats", type=int, default=1)
    args = ap.parse_args(argv)
    with threadpool_limits(1):
        results = [
            run(dt, args.max_nfev, args.random, args.repeats, args.naive_repeats) for dt in args.dts
        ]
    print(
        f"max_nfev = {args.max_nfev}; best of {args.repeats} ({args.naive_repeats} for naive); "
        "1 BLAS thread"
    )
    for res in results:
        rows = res["rows"]
        floor = rows["lstsq"][0]
        ref = rows["eval-K"][0]
        print(
            f"\ndt = {res['dt']}: N = {res['n']}, A {res['shape'][0]} x {res['shape'][1]}, "
            f"{res['n_starts']} start chromosomes (uniform, paper, random)"
        )
        print(
            f"{'':9s} {'ms/eval':>9s} {'/lstsq':>8s} {'/eval-K':>8s} {'gm mse':>10s} {'max|err|':>10s}"
        )
        for name, (sec, mse, maxe) in rows.items():
            print(
                f"{name:9s} {sec * 1e3:9.2f} {sec / floor:8.2f} {sec / ref:8.2f} "
                f"{mse:10.3e} {maxe:10.3e}"
            )
        print(f"{'start':9s} {'':9s} {'':8s} {'':8s} {res['start_mse']:10.3e}  (before refinement)")
        print(
            f"ratios: naive / Kaufman = {rows['naive'][0] / ref:.1f}x, "
            f"naive / Golub-Pereyra = {rows['naive'][0] / rows['eval-GP'][0]:.1f}x, "
            f"eval-K / lstsq = {ref / floor:.1f}x, eval-LS / lstsq = {rows['eval-LS'][0] / floor:.1f}x"
        )


if __name__ == "__main__":
    main()
