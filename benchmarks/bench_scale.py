"""Cost of one evaluation against the length of the flight log, and what it does to the test error.

For each log length (default 1k, 10k and 100k samples; ``--sizes`` adds 500000, left out of the
default because its final streamed refit alone takes about 16 CPU seconds), a flight
log is simulated: the default sum-of-sines excitation, unequal inertias (0.5 / 0.7 / 0.9), sampled
at ``--rate`` Hz, with Gaussian noise of ``--noise`` times the torque RMS on the training torques;
the test window is the exact torques of the ``--test-seconds`` that follow, 1 s after the log.
Two methods score the same chromosomes (uniform partitions and random ones from a fixed seed),
with the generalising objectives (blocked cross-validation, smoothness-regularised fit):

* ``default``: the GA's evaluations on an evenly spread subset of at most ``--subset`` samples
  (:func:`problems.quadrotor.scoring.sample_subset.evaluation_subset`) by the normal-equation linear
  step (:func:`~problems.quadrotor.scoring.generalising.evaluate_generalising`, ``linear="normal"``); the chosen
  chromosome's model refitted on every sample in chunks
  (:func:`problems.quadrotor.scoring.streamed.streamed_refit`);
* ``exact``: the in-memory QR path on every sample
  (:func:`~problems.quadrotor.scoring.generalising.evaluate_generalising`, ``linear="qr"``, then
  :func:`~problems.quadrotor.scoring.generalising.refit_model`), run only up to ``--exact-max``
  samples (at 100k: 49.5 CPU s and a 2.7 GB peak per evaluation, against 0.35 s and 51 MB).

Printed per method: CPU seconds per evaluation (mean over the chromosomes; ``time.process_time``,
which with one BLAS thread is the compute time whatever else runs on the machine), the peak memory
of the evaluations and of the final refit (``tracemalloc``: NumPy's allocations, over what was
allocated before), the refit time, and the test-window relative RMS torque error of the model of
the chromosome each method ranks best (its smallest hold-out MSE); with the ratios exact / default.
One BLAS thread, as in the evaluation backends.

Run: ``python -m benchmarks.bench_scale [--sizes 1000 10000 100000 500000] [--exact-max 100000]``.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from threadpoolctl import threadpool_limits

from problems.quadrotor.assessment import relative_rms_torque_error
from problems.quadrotor.cases import SINES, UNEQUAL_PARAMS
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.physics import TORQUE_COLUMNS, dataset_arrays, simulate_dataset
from problems.quadrotor.scoring import (
    MAX_NFEV,
    HoldoutSplit,
    SplitData,
    evaluate_generalising,
    evaluation_subset,
    refit_model,
    streamed_refit,
)
from problems.quadrotor.solve import Regulariser


def make_log(n: int, rate: float, noise: float, test_seconds: float, seed: int):
    """``(train, test)`` data sets: ``n`` noisy samples at ``rate`` Hz, then the exact test."""
    dt = 1.0 / rate
    t_train = (n - 1) * dt
    df = simulate_dataset(
        SINES.trajectory,
        dt=dt,
        duration=t_train + 1.0 + test_seconds,
        params=UNEQUAL_PARAMS,
        **dict(SINES.options),
    )
    train = df.iloc[:n].copy()
    tau = train[list(TORQUE_COLUMNS)].to_numpy()
    rms = float(np.sqrt(np.mean(tau**2)))
    rng = np.random.default_rng(seed)
    train[list(TORQUE_COLUMNS)] = tau + rng.normal(0.0, noise * rms, tau.shape)
    test = df[df["t"] >= t_train + 1.0].reset_index(drop=True)
    return train, test


def _split(t, q, dq, ddq, tau) -> SplitData:
    return SplitData(t, q, dq, ddq, tau, HoldoutSplit(), Regulariser("smooth"))


def _measure(fn):
    """``(result, CPU seconds, peak bytes over the current allocation)`` of ``fn()``."""
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    t0 = time.process_time()
    out = fn()
    seconds = time.process_time() - t0
    return out, seconds, tracemalloc.get_traced_memory()[1] - base


def run_method(name: str, train, test, chromosomes, subset: int, max_nfev: int) -> dict:
    t, q, dq, ddq, tau = dataset_arrays(train)
    if name == "default":

        def setup():
            idx = evaluation_subset(t, q, subset)
            return _split(t[idx], q[idx], dq[idx], ddq[idx], tau[idx])

        linear = "normal"
        refit = lambda g, d, lam: streamed_refit(g, d, lam, q, dq, ddq, tau)  # noqa: E731
    else:

        def setup():
            return _split(t, q, dq, ddq, tau)

        linear, refit = "qr", refit_model
    data, setup_s, setup_peak = _measure(setup)
    evs, eval_s, eval_peak = _measure(
        lambda: [
            evaluate_generalising(g, data, max_nfev=max_nfev, linear=linear) for g in chromosomes
        ]
    )
    best = min(evs, key=lambda ev: ev.objectives[0])
    model, refit_s, refit_peak = _measure(lambda: refit(best.genes, data, best.regularisation))
    return {
        "n_eval": data.full.regression.n_samples,
        "setup_s": setup_s,
        "eval_s": eval_s / len(chromosomes),
        "eval_peak": max(setup_peak, eval_peak),
        "refit_s": refit_s,
        "refit_peak": refit_peak,
        "holdout_mse": float(best.objectives[0]),
        "test_error": relative_rms_torque_error(model, test),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--exact-max", type=int, default=10_000, help="largest log for 'exact'")
    ap.add_argument("--subset", type=int, default=3000, help="samples the GA evaluates")
    ap.add_argument("--rate", type=float, default=100.0, help="log rate, Hz")
    ap.add_argument("--noise", type=float, default=0.01, help="torque noise / torque RMS")
    ap.add_argument("--test-seconds", type=float, default=30.0)
    ap.add_argument("--chromosomes", type=int, default=4, help="uniform + random")
    ap.add_argument("--max-nfev", type=int, default=MAX_NFEV)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(2026)
    chromosomes = [uniform_genes()] + [
        rng.integers(1, 1 << 16, 24) for _ in range(args.chromosomes - 1)
    ]
    print(
        f"log: excitation, Ix/Iy/Iz 0.5/0.7/0.9, {args.rate:g} Hz, torque noise {args.noise:g} x "
        f"RMS; test: the next {args.test_seconds:g} s (exact); {len(chromosomes)} chromosomes, "
        f"max_nfev {args.max_nfev}, default subset {args.subset} samples; 1 BLAS thread"
    )
    print(
        f"{'samples':>8s} {'method':8s} {'evaluated':>9s} {'s/eval':>8s} {'eval MB':>8s} "
        f"{'refit s':>8s} {'refit MB':>8s} {'test err':>9s}"
    )
    tracemalloc.start()
    with threadpool_limits(1):
        for n in args.sizes:
            train, test = make_log(n, args.rate, args.noise, args.test_seconds, seed=n)
            rows = {}
            for name in ("default", "exact"):
                if name == "exact" and n > args.exact_max:
                    continue
                r = rows[name] = run_method(
                    name, train, test, chromosomes, args.subset, args.max_nfev
                )
                print(
                    f"{n:8d} {name:8s} {r['n_eval']:9d} {r['eval_s']:8.3f} "
                    f"{r['eval_peak'] / 2**20:8.1f} {r['refit_s']:8.2f} "
                    f"{r['refit_peak'] / 2**20:8.1f} {r['test_error']:9.4%}"
                )
            if "exact" in rows:
                d, e = rows["default"], rows["exact"]
                print(
                    f"{'':8s} exact / default: time {e['eval_s'] / d['eval_s']:.1f}x, "
                    f"memory {e['eval_peak'] / d['eval_peak']:.1f}x; test error default / exact "
                    f"{d['test_error'] / e['test_error']:.3f}"
                )
            else:
                print(f"{'':8s} exact skipped (> --exact-max {args.exact_max})")
    tracemalloc.stop()


if __name__ == "__main__":
    main()
