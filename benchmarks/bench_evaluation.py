"""Cost of one chromosome evaluation (Nemes 2016, section 6, steps 1-7) against its floors.

On the paper's training data (paper trajectory, paper inertias) at each sample spacing, times,
side by side and as ratios, with single-threaded BLAS (as in the evaluation backends):

* ``lstsq``: one bare ``numpy.linalg.lstsq`` of a prebuilt A (the floor);
* ``eval-LS``: steps 1-4 only (assembly + SVD least squares, no refinement);
* ``eval-K`` / ``eval-GP``: a full evaluation (assembly + LS + variable-projection refinement
  with the analytic Kaufman / Golub-Pereyra Jacobian + the final re-solve at the rounded genes);
* ``eval-K-qrt``: ``eval-K`` with the compact-WY blocked QR (``blocked_qr=True``: the same
  factorisation with other rounding, so not the paper protocol's default);
* ``naive``: the same refinement with ``least_squares``' finite-difference Jacobian of the
  projected residual, which re-solves the linear least squares at every call;
* ``gen-LS`` / ``gen-K`` / ``gen-K-qr``: the generalising evaluation, what
  ``python -m experiments.identify`` runs by default (blocked cross-validation over 8 time
  blocks, the smoothness penalty's strength chosen from 8 candidates): without refinement; with
  the default refinement on the normal-equation linear step (the default); the same scoring
  every candidate strength in every fold (``gen-K-all``: the cross-validation without its early
  stop, bit-identical results); and with the Householder-QR linear step (the reference it is
  tested against);
* ``smooth-K``: issue 24's default (``--method smooth-ga``): one evaluation of the GA's
  problem (:class:`~problems.quadrotor.smooth_ga.SmoothGA`: cubic B-splines, the class search's
  entries, knot-count genes, the inner 80 % of the samples, the same cross-validated scoring
  and refinement), on the class search's uniform-knot point and random chromosomes of its
  layout whose knot intervals the data support (those it rejects before any fit are redrawn); its error columns are the inner part's held-out errors (not comparable with the
  others'). The line after the table gives its cost over ``gen-K``'s, the old default's;

timed in the allocator setting every backend evaluates in
(:func:`evo.backends.allocator.retain_freed_memory`; ``--default-malloc`` leaves the C library's
defaults, whose page faults show as system time), in CPU seconds (``time.process_time``: user
plus system; with one BLAS thread the compute time, whatever else
runs on the machine) round-robin (best of the repeats) and averaged over the same start chromosomes (uniform
partitions, the paper's printed chromosome and random ones from a fixed seed), with the
geometric mean of the final mean square error and the mean of the maximum absolute torque
error. Every refinement gets the same
``max_nfev`` (``least_squares`` does not count finite-difference calls), so the analytic and
naive refinements take the same number of iterations.

Run: ``python -m benchmarks.bench_evaluation [--dts 0.01 0.001] [--max-nfev 4] [--random 2]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from evo.backends.allocator import retain_freed_memory
from problems.quadrotor.fuzzy import breakpoints, decode_genes, split_groups, uniform_genes
from problems.quadrotor.physics import dataset_arrays, simulate_dataset
from problems.quadrotor.scoring import (
    MAX_NFEV,
    HoldoutSplit,
    SplitData,
    evaluate_chromosome,
    evaluate_generalising,
    group_breakpoints,
)
from problems.quadrotor.smooth_ga import SmoothGA
from problems.quadrotor.solve import Regulariser, TrainingData

PAPER_GENES = np.array([
    61029, 8550, 10175, 18348, 6668, 22470, 11993, 57404, 608, 18024, 25310, 39946,
    26698, 53573, 39807, 47476, 1909, 46, 52007, 47288, 3712, 920, 50956, 5174,
])  # fmt: skip


def supported_random_genes(sga: SmoothGA, rng: np.random.Generator) -> np.ndarray:
    """A random chromosome of ``sga``'s GA problem that the evaluation fits: its knot
    intervals all hold training samples (:mod:`problems.quadrotor.fuzzy.support`) and its
    structure has fewer consequents than equations. The ones rejected before any fit are
    redrawn (they would make the timing look cheaper than the GA's work)."""
    while True:
        genes = rng.integers(1, 1 << 16, sga.problem.layout.n_genes)
        try:
            data, fixed = sga.problem.resolve(genes)
        except ValueError:  # too many consequents for the data
            continue
        bs = group_breakpoints(split_groups(fixed, data.group_sizes))
        if not data.fit.regression.unsupported_interval(bs):
            return genes


def run(dt: float, max_nfev: int, n_random: int, repeats: int, naive_repeats: int) -> dict:
    """Time every method on every start, interleaved (round-robin), best of the repeats."""
    df = simulate_dataset("paper", dt=dt)
    data = TrainingData.from_dataset(df)
    split = SplitData(*dataset_arrays(df), HoldoutSplit(), Regulariser("smooth"))
    rng = np.random.default_rng(2016)
    starts = [uniform_genes(), PAPER_GENES] + [
        rng.integers(1, 1 << 16, 24) for _ in range(n_random)
    ]
    methods = {
        "lstsq": None,
        "eval-LS": {"refine": False},
        "eval-K": {"max_nfev": max_nfev, "jacobian": "kaufman"},
        "eval-K-qrt": {"max_nfev": max_nfev, "jacobian": "kaufman", "blocked_qr": True},
        "eval-GP": {"max_nfev": max_nfev, "jacobian": "golub-pereyra"},
        "naive": {"max_nfev": max_nfev, "jacobian": "2-point"},
        "gen-LS": {"refine": False, "generalising": True},
        "gen-K": {"max_nfev": max_nfev, "generalising": True},
        "gen-K-all": {"max_nfev": max_nfev, "generalising": True, "all_scores": True},
        "gen-K-qr": {"max_nfev": max_nfev, "generalising": True, "linear": "qr"},
        "smooth-K": {"smooth": True},
    }
    sga = SmoothGA.build(df, max_nfev=max_nfev)
    smooth_starts = [sga.reference_genes] + [
        supported_random_genes(sga, rng) for _ in range(len(starts) - 1)
    ]
    best = {m: np.full(len(starts), np.inf) for m in methods}
    mse = {m: np.zeros(len(starts)) for m in methods}
    maxe = {m: np.zeros(len(starts)) for m in methods}
    start_mse = np.zeros(len(starts))
    for s, g in enumerate(starts):
        A = data.regression.matrix([breakpoints(a) for a in decode_genes(g)])
        for rep in range(max(repeats, naive_repeats)):
            for name, kw in methods.items():
                if rep >= (naive_repeats if name == "naive" else repeats):
                    continue
                t0 = time.process_time()
                if kw is None:
                    c = np.linalg.lstsq(A, data.y, rcond=None)[0]
                elif "smooth" in kw:
                    ev = sga.problem.evaluate_one(smooth_starts[s])
                elif "generalising" in kw:
                    opts = {k: v for k, v in kw.items() if k != "generalising"}
                    ev = evaluate_generalising(g, split, **opts)
                else:
                    ev = evaluate_chromosome(g, data, **kw)
                best[name][s] = min(best[name][s], time.process_time() - t0)
                if kw is None:
                    r = data.y - A @ c
                    mse[name][s], maxe[name][s] = float(np.mean(r * r)), float(np.abs(r).max())
                else:
                    mse[name][s], maxe[name][s] = ev.objectives[0], ev.objectives[1]
                    if "generalising" not in kw and "smooth" not in kw:
                        start_mse[s] = ev.start_objectives[0]
    rows = {
        m: (float(best[m].mean()), float(np.exp(np.log(mse[m]).mean())), float(maxe[m].mean()))
        for m in methods
    }
    return {
        "dt": dt,
        "n": data.regression.n_samples,
        "shape": (3 * data.regression.n_samples, data.regression.n_linear),
        "rows": rows,
        "start_mse": float(np.exp(np.log(start_mse).mean())),
        "n_starts": len(starts),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dts", type=float, nargs="+", default=[0.01, 0.001])
    ap.add_argument("--max-nfev", type=int, default=MAX_NFEV)
    ap.add_argument("--random", type=int, default=2, help="random start chromosomes")
    ap.add_argument("--repeats", type=int, default=3, help="best-of repeats (analytic, lstsq)")
    ap.add_argument("--naive-repeats", type=int, default=2)
    ap.add_argument(
        "--default-malloc",
        action="store_true",
        help="keep the C library's allocator defaults (the backends' setting otherwise)",
    )
    args = ap.parse_args(argv)
    allocator = "C library defaults"
    if not args.default_malloc:
        allocator = "freed memory kept" if retain_freed_memory() else "C library defaults"
    with threadpool_limits(1):
        results = [
            run(dt, args.max_nfev, args.random, args.repeats, args.naive_repeats) for dt in args.dts
        ]
    print(
        f"max_nfev = {args.max_nfev}; best of {args.repeats} ({args.naive_repeats} for naive); "
        f"1 BLAS thread; allocator: {allocator}"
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
        print("(gen-* rows: mse and max|err| are the cross-validation's held-out errors)")
        print(
            f"ratios: naive / Kaufman = {rows['naive'][0] / ref:.1f}x, "
            f"naive / Golub-Pereyra = {rows['naive'][0] / rows['eval-GP'][0]:.1f}x, "
            f"eval-K / lstsq = {ref / floor:.1f}x, eval-LS / lstsq = {rows['eval-LS'][0] / floor:.1f}x; "
            f"old default (gen-K) / lstsq = {rows['gen-K'][0] / floor:.1f}x"
        )
        print(
            f"one default evaluation (smooth-K) / the old default's (gen-K) = "
            f"{rows['smooth-K'][0] / rows['gen-K'][0]:.2f} (target <= 1)"
        )


if __name__ == "__main__":
    main()
