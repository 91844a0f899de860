"""The engine's presets beside pymoo's NSGA-II on ZDT1, ZDT2, ZDT3 and DTLZ2 (search quality).

In one process, at a fixed evaluation budget (default 10,000) and over several seeds
(default 5), runs pymoo 0.6's ``NSGA2(pop_size=100)`` with its defaults (SBX eta 15, polynomial
mutation eta 20, duplicate elimination) and this engine's presets on

* ZDT1, ZDT2, ZDT3 (30 variables), reference point (1.1, 1.1);
* DTLZ2 with 12 variables and 3 objectives, reference point (1.1, 1.1, 1.1).

Both solve the same problem: pymoo searches real ``x`` in ``[0, 1]^n``; the engine searches
Gray-coded integer genes of ``--bits`` bits each, decoded as ``x = gene / (2**bits - 1)``
(:mod:`problems.benchmarks`). pymoo's final solutions are re-evaluated with the same objective
functions (``objectives_of_x`` of :mod:`problems.benchmarks`), and every front is scored by its
hypervolume ratio ``HV(front) / HV(true front)`` (moocore, through
:func:`evo.history.hypervolume`), the true front being ``true_front(--front-points)`` of the
same problem with the same reference point.

Printed per problem and method: the median HV ratio over seeds (and its minimum), the median
wall time per run and per generation, and each as a ratio to pymoo's. A second table checks that
every ranker with crowding diversity (``nsga2`` with the ranker replaced) keeps a positive
hypervolume on DTLZ2 and ZDT2 in every seed.

Run: ``python benchmarks/bench_engine.py [--seeds 5] [--evaluations 10000] [--bits 16]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import evo
from evo.config import Termination, preset
from evo.history import hypervolume
from problems.benchmarks import get_problem
from problems.benchmarks.pymoo_reference import run_pymoo_nsga2

PROBLEMS = {
    "zdt1": {"n_vars": 30},
    "zdt2": {"n_vars": 30},
    "zdt3": {"n_vars": 30},
    "dtlz2": {"n_vars": 12, "n_objectives": 3},
}
RANKERS = ("block", "slice", "quantity", "weighted-sum")


def reference_point(problem) -> np.ndarray:
    return np.full(problem.n_objectives, 1.1)


def run_engine(problem, config, evaluations: int, seed: int) -> tuple[np.ndarray, float, int]:
    """One engine run: ``(front objectives, wall seconds, generations including generation 0)``."""
    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=config,
        termination=Termination(max_evaluations=evaluations),
        seed=seed,
    )
    wall = time.perf_counter() - start
    return result.front_objectives, wall, result.generations + 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds per problem and method")
    parser.add_argument("--evaluations", type=int, default=10_000, help="evaluation budget")
    parser.add_argument("--bits", type=int, default=16, help="bits per gene for the engine")
    parser.add_argument(
        "--presets",
        nargs="+",
        default=["nsga2", "general", "nemes2016"],
        help="engine presets to compare",
    )
    parser.add_argument("--front-points", type=int, default=10_000, help="true-front sample")
    parser.add_argument("--no-rankers", action="store_true", help="skip the ranker check")
    args = parser.parse_args(argv)
    seeds = range(1, args.seeds + 1)

    print(
        f"budget {args.evaluations} evaluations, seeds {list(seeds)}, engine genes of "
        f"{args.bits} bits; HV ratio = HV(front) / HV(true front), reference point 1.1"
    )
    header = (
        f"{'problem':7} {'method':10} {'HV ratio':>9} {'(min)':>7} {'vs pymoo':>9} "
        f"{'wall s':>7} {'vs pymoo':>9} {'ms/gen':>7} {'vs pymoo':>9} {'gens':>5}"
    )
    print(header)
    print("-" * len(header))
    best_ok = True
    for name, options in PROBLEMS.items():
        problem = get_problem(name, bits=args.bits, **options)
        ref = reference_point(problem)
        true_hv = hypervolume(problem.true_front(args.front_points), ref)
        rows = {}
        methods = ["pymoo"] + list(args.presets)
        for method in methods:
            ratios, walls, per_gen, gens = [], [], [], []
            for seed in seeds:
                if method == "pymoo":
                    front, wall, n_gen = run_pymoo_nsga2(name, problem, args.evaluations, seed)
                else:
                    front, wall, n_gen = run_engine(problem, preset(method), args.evaluations, seed)
                ratios.append(hypervolume(front, ref) / true_hv)
                walls.append(wall)
                per_gen.append(wall / n_gen)
                gens.append(n_gen)
            rows[method] = (
                statistics.median(ratios),
                min(ratios),
                statistics.median(walls),
                statistics.median(per_gen),
                statistics.median(gens),
            )
        base = rows["pymoo"]
        for method in methods:
            hv, hv_min, wall, gen_time, n_gen = rows[method]
            print(
                f"{name:7} {method:10} {hv:9.4f} {hv_min:7.4f} {hv / base[0]:9.3f} "
                f"{wall:7.3f} {wall / base[2]:9.3f} {1e3 * gen_time:7.2f} "
                f"{gen_time / base[3]:9.3f} {n_gen:5.0f}"
            )
        engine_best = max(rows[m][0] for m in args.presets)
        best_preset = max(args.presets, key=lambda m: rows[m][0])
        faster = rows[best_preset][3] <= base[3]
        ok = engine_best >= base[0] and faster
        best_ok &= ok
        print(
            f"{name:7} best preset {best_preset}: HV ratio {engine_best:.4f} vs pymoo "
            f"{base[0]:.4f}, time per generation {'<=' if faster else '>'} pymoo's: "
            f"{'PASS' if ok else 'FAIL'}"
        )
        print()

    ranker_ok = True
    if not args.no_rankers:
        print("every ranker with crowding diversity (nsga2 preset, ranker replaced): HV ratio")
        print(f"{'problem':7} {'ranker':13} {'median':>8} {'min':>8} {'all > 0':>8}")
        for name in ("dtlz2", "zdt2"):
            problem = get_problem(name, bits=args.bits, **PROBLEMS[name])
            ref = reference_point(problem)
            true_hv = hypervolume(problem.true_front(args.front_points), ref)
            for ranker in RANKERS:
                config = preset("nsga2").replace(ranker=ranker)
                ratios = [
                    hypervolume(run_engine(problem, config, args.evaluations, s)[0], ref) / true_hv
                    for s in seeds
                ]
                positive = all(r > 0 for r in ratios)
                ranker_ok &= positive
                print(
                    f"{name:7} {ranker:13} {statistics.median(ratios):8.4f} {min(ratios):8.4f} "
                    f"{'yes' if positive else 'NO':>8}"
                )
    print()
    print(
        f"acceptance: best preset >= pymoo on every problem and time per generation <= "
        f"pymoo's: {'PASS' if best_ok else 'FAIL'}; every ranker HV > 0: "
        f"{'PASS' if ranker_ok else 'FAIL'}"
    )
    return 0 if best_ok and ranker_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
