"""The cross-validation's early-stopping strength search against scoring every strength.

For the paper's data and the generalisation benchmark's training flights, the default
generalising evaluation of the same random chromosomes with the early-stopping search
(``evaluate_generalising``'s default) and with the exhaustive one (``all_scores=True``),
interleaved, best of the repeats, in CPU seconds with one BLAS thread: the fold fits (Cholesky
factorisations) per search, the time per evaluation, their ratio, and whether every objective,
gene and strength is bit-identical.

Run: ``python -m benchmarks.bench_cv_search [--chromosomes 20] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from evo.backends.allocator import retain_freed_memory
from experiments._cli import positive_int
from problems.quadrotor.cases import get_case
from problems.quadrotor.physics import dataset_arrays, simulate_dataset
from problems.quadrotor.scoring import HoldoutSplit, SplitData, evaluate_generalising
from problems.quadrotor.solve import CrossValidationWork, Regulariser

CASES = ("paper", "unequal-sines-noisy", "small-sines-noisy", "unequal-wide")


def _training(case: str):
    df = simulate_dataset("paper", dt=0.01) if case == "paper" else get_case(case).datasets()[0]
    return SplitData(*dataset_arrays(df), HoldoutSplit(), Regulariser("smooth"))


def run(case: str, n_chromosomes: int, repeats: int) -> dict:
    data = _training(case)
    rng = np.random.default_rng(12)
    chromosomes = [rng.integers(1, 1 << 16, data.n_genes) for _ in range(n_chromosomes)]
    best = {True: np.full(n_chromosomes, np.inf), False: np.full(n_chromosomes, np.inf)}
    fits = {True: 0.0, False: 0.0}
    identical = True
    for rep in range(repeats):
        for i, g in enumerate(chromosomes):
            results = {}
            for every in (True, False) if (rep + i) % 2 else (False, True):
                with CrossValidationWork() as count:
                    t0 = time.process_time()
                    results[every] = evaluate_generalising(g, data, all_scores=every)
                    best[every][i] = min(best[every][i], time.process_time() - t0)
                if rep == 0:
                    fits[every] += count.fits / count.searches / n_chromosomes
            a, b = results[True], results[False]
            identical &= bool(
                np.array_equal(a.objectives, b.objectives)
                and np.array_equal(a.genes, b.genes)
                and a.regularisation == b.regularisation
            )
    folds = len(data.folds)
    return {
        "case": case,
        "candidates": folds * len(data.regulariser.lambdas),
        "fits": fits,
        "ms": {k: float(v.mean()) * 1e3 for k, v in best.items()},
        "identical": identical,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--chromosomes", type=positive_int, default=20, help="random chromosomes per case"
    )
    ap.add_argument("--repeats", type=positive_int, default=3, help="best-of repeats")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    args = ap.parse_args(argv)
    retain_freed_memory()
    with threadpool_limits(1):
        rows = [run(c, args.chromosomes, args.repeats) for c in args.cases]
    print(
        f"{args.chromosomes} random chromosomes per case, best of {args.repeats}, 1 BLAS thread, "
        "CPU ms per evaluation"
    )
    print(
        f"{'case':20s} {'fits/search':>12s} {'(all)':>6s} {'ms early':>9s} {'ms all':>8s} "
        f"{'ratio':>6s}  identical"
    )
    for r in rows:
        print(
            f"{r['case']:20s} {r['fits'][False]:12.1f} {r['fits'][True]:6.0f} "
            f"{r['ms'][False]:9.2f} {r['ms'][True]:8.2f} "
            f"{r['ms'][False] / r['ms'][True]:6.3f}  {'yes' if r['identical'] else 'NO'}"
        )


if __name__ == "__main__":
    main()
