"""Cost of one chromosome evaluation (Nemes 2016, section 6, steps 1-7) against its floors.

On the paper's training data (paper trajectory, paper inertias) at each sample spacing, times,
side by side and as ratios, with single-threaded BLAS (as in the evaluation backends):

* ``lstsq``: one bare ``numpy.linalg.lstsq`` of the prebuilt A (the floor);
* ``eval-LS``: steps 1-4 only (assembly + SVD least squares, no refinement);
* ``eval-GP`` / ``eval-K``: a full evaluation (assembly + LS + variable-projection refinement
  with the analytic Golub-Pereyra / Kaufman Jacobian + the final re-solve);
* ``naive``: the same refinement with ``least_squares``' finite-difference Jacobian, which
  re-solves the linear least squares at every call;

and the final mean square and maximum absolute torque errors of each. Every refinement gets the
same ``max_nfev`` (``least_squares`` does not count the finite-difference calls), so the
analytic and naive refinements take the same number of iterations.

Run: ``python -m benchmarks.bench_evaluation [--dts 0.01 0.001] [--max-nfev 5] [--repeats 5]``.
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


def _best(fn, repeats: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run(dt: float, max_nfev: int, repeats: int, naive_repeats: int) -> dict:
    data = TrainingData.from_dataset(simulate_dataset("paper", dt=dt))
    genes = uniform_genes()
    bs = [breakpoints(a) for a in decode_genes(genes)]
    A = data.regression.matrix(bs)
    rows = {}
    rows["lstsq"] = _best(lambda: np.linalg.lstsq(A, data.y, rcond=None), repeats)
    rows["eval-LS"] = _best(lambda: evaluate_chromosome(genes, data, refine=False), repeats)
    for name, jac, reps in [
        ("eval-GP", "golub-pereyra", repeats),
        ("eval-K", "kaufman", repeats),
        ("naive", "2-point", naive_repeats),
    ]:
        rows[name] = _best(
            lambda jac=jac: evaluate_chromosome(genes, data, max_nfev=max_nfev, jacobian=jac), reps
        )
    return {
        "dt": dt,
        "n": data.regression.n_samples,
        "shape": A.shape,
        "rows": rows,
        "A": A,
        "y": data.y,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dts", type=float, nargs="+", default=[0.01, 0.001])
    ap.add_argument("--max-nfev", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--naive-repeats", type=int, default=1)
    args = ap.parse_args(argv)
    with threadpool_limits(1):
        results = [run(dt, args.max_nfev, args.repeats, args.naive_repeats) for dt in args.dts]
    print(
        f"max_nfev = {args.max_nfev}; best of {args.repeats} ({args.naive_repeats} for naive); 1 BLAS thread"
    )
    for res in results:
        rows = res["rows"]
        floor = rows["lstsq"][0]
        ev_gp = rows["eval-GP"][0]
        print(f"\ndt = {res['dt']}: N = {res['n']}, A {res['shape'][0]} x {res['shape'][1]}")
        print(
            f"{'':10s} {'ms':>10s} {'/lstsq':>8s} {'/eval-GP':>9s} {'mse':>11s} {'max|err|':>11s}"
        )
        for name, (sec, out) in rows.items():
            if name == "lstsq":
                r = res["y"] - res["A"] @ out[0]
                mse, maxe = float(np.mean(r * r)), float(np.abs(r).max())
            else:
                mse, maxe = out.objectives[0], out.objectives[1]
            print(
                f"{name:10s} {sec * 1e3:10.2f} {sec / floor:8.2f} {sec / ev_gp:9.2f} "
                f"{mse:11.3e} {maxe:11.3e}"
            )
        start = rows["eval-GP"][1].start_objectives
        print(
            f"{'start':10s} {'':10s} {'':8s} {'':9s} {start[0]:11.3e} {start[1]:11.3e}  (uniform + LS)"
        )
        print(
            f"ratios: naive / analytic GP = {rows['naive'][0] / ev_gp:.1f}x, "
            f"naive / Kaufman = {rows['naive'][0] / rows['eval-K'][0]:.1f}x, "
            f"eval-GP / lstsq = {ev_gp / floor:.1f}x, eval-K / lstsq = {rows['eval-K'][0] / floor:.1f}x"
        )


if __name__ == "__main__":
    main()
