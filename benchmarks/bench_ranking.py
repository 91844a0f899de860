"""Ranking speed beside moocore's and pymoo's non-dominated sorting, measured in the same run.

For N = 1e3, 1e4, 1e5 random objectives (M = 3, uniform on the unit cube) it times every ranker
of :mod:`evo.ranking` next to ``moocore.pareto_rank`` and pymoo's non-dominated sorting (its
default ``NonDominatedSorting().do``, which pymoo 0.6.2 delegates to moocore, and its compiled
efficient non-dominated sort), and prints each time as a ratio to ``pareto_rank``. Then it times
quantity dominance at N = 1e6 against one ``numpy.argsort`` of the ``(N, M)`` objective array
(``axis=0``: the M column sorts quantity dominance needs). The closing lines check the targets of
issue 4: slice and quantity within 2x of ``pareto_rank`` and block within 10x at N = 1e4, and
quantity at N = 1e6 within 5x of the argsort.

Block ranking is ``O(M N^2 / 64)`` (a few seconds at N = 1e5) and pymoo's efficient sort about
a second there; both are skipped above N = 2e5 unless ``--block-large`` / ``--pymoo-large`` is
given, so the default run stays well under a minute. Every time is the best of ``--repeat``
runs (one run above N = 1e4). Usage::

    python benchmarks/bench_ranking.py [--sizes 1000 10000 100000] [--block-large] [--ties]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import moocore
import numpy as np

from evo.ranking import rank

#: above this N, block ranking and pymoo's ENS run only when asked for (they are superlinear)
LARGE = 200_000


def interleaved_best(candidates: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Smallest wall time (s) of each candidate over ``repeat`` rounds.

    Each round calls every candidate once, in turn, so a change of machine load during the run
    affects all of them alike and the ratios stay fair.
    """
    best = dict.fromkeys(candidates, np.inf)
    for _ in range(max(1, repeat)):
        for name, fn in candidates.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def brute_force_fronts(f: np.ndarray) -> np.ndarray:
    """1-based non-dominated front of each row of ``f`` ``(n, M)``, by repeated peeling (O(n^2))."""
    dominates = np.all(f[:, None] <= f[None], axis=2) & np.any(f[:, None] < f[None], axis=2)
    fronts = np.zeros(len(f))
    left = np.ones(len(f), dtype=bool)
    k = 0
    while left.any():
        k += 1
        current = left & ~(dominates & left[:, None]).any(axis=0)
        fronts[current] = k
        left &= ~current
    return fronts


def pymoo_functions() -> dict[str, Callable[[np.ndarray], object]]:
    """pymoo's sorters, or an empty dict (with a note) when pymoo is not installed."""
    try:
        from pymoo.functions import load_function
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
    except ImportError:
        print(
            "note: pymoo is not installed (pip install 'fuzzygenetic[bench]'); its columns are skipped"
        )
        return {}
    ens = load_function("efficient_non_dominated_sort")
    nds = NonDominatedSorting()
    return {
        "pymoo NDS": lambda f: nds.do(f, return_rank=True),
        "pymoo ENS": ens,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    parser.add_argument("--objectives", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--block-large", action="store_true", help="also time block at N > 2e5")
    parser.add_argument("--pymoo-large", action="store_true", help="also time pymoo ENS at N > 2e5")
    parser.add_argument(
        "--million", type=int, default=1_000_000, help="N of the argsort test (0: skip)"
    )
    parser.add_argument("--ties", action="store_true", help="round objectives to 2 decimals")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    m = args.objectives
    others = pymoo_functions()
    rankers = ["block", "slice", "quantity", "weighted-sum"]
    columns = ["pareto_rank", *others, *rankers]
    print(
        f"M = {m} objectives, uniform random{' rounded to 0.01' if args.ties else ''}; "
        "times in ms (ratio to moocore.pareto_rank)"
    )
    print(f"{'N':>8}  " + "  ".join(f"{c:>20}" for c in columns))
    ratios: dict[tuple[str, int], float] = {}
    for n in args.sizes:
        f = rng.random((n, m))
        if args.ties:
            f = np.round(f, 2)
        repeat = args.repeat if n <= 10_000 else 1
        # correctness check against an independent brute-force non-dominated sort
        check = f[: min(n, 2_000)]
        if not np.array_equal(rank(check, "slice"), brute_force_fronts(check)):
            raise RuntimeError("slice ranks disagree with a brute-force non-dominated sort")
        candidates: dict[str, Callable[[], object]] = {
            "pareto_rank": lambda f=f: moocore.pareto_rank(f)
        }
        for name, fn in others.items():
            if not (name == "pymoo ENS" and n > LARGE and not args.pymoo_large):
                candidates[name] = lambda f=f, fn=fn: fn(f)
        for name in rankers:
            if not (name == "block" and n > LARGE and not args.block_large):
                candidates[name] = lambda f=f, name=name: rank(f, name)
        times = interleaved_best(candidates, repeat)
        base = times["pareto_rank"]
        cells = []
        for name in columns:
            if name not in times:
                cells.append(f"{'skipped':>20}")
                continue
            ratios[name, n] = times[name] / base
            cells.append(f"{times[name] * 1e3:10.2f} ({times[name] / base:6.2f}x)")
        print(f"{n:>8}  " + "  ".join(f"{c:>20}" for c in cells))
    if any(n > LARGE for n in args.sizes):
        if not args.block_large:
            print("note: block at N > 2e5 skipped (O(M N^2 / 64)); pass --block-large")
        if "pymoo ENS" in others and not args.pymoo_large:
            print("note: pymoo ENS at N > 2e5 skipped (superlinear); pass --pymoo-large")

    q_ratio = None
    if args.million:
        n = args.million
        f = rng.random((n, m))
        times = interleaved_best(
            {
                "argsort": lambda: np.argsort(f, axis=0),
                "column": lambda: np.argsort(f[:, 0]),
                "quantity": lambda: rank(f, "quantity"),
            },
            3,
        )
        t_arg, t_col, t_q = times["argsort"], times["column"], times["quantity"]
        q_ratio = t_q / t_arg
        print(
            f"\nquantity at N = {n:,}: {t_q * 1e3:.1f} ms; numpy.argsort(objectives, axis=0) "
            f"{t_arg * 1e3:.1f} ms -> {q_ratio:.2f}x (one column's argsort {t_col * 1e3:.1f} ms, "
            f"{t_q / t_col:.2f}x)"
        )

    print("\ntargets (issue 4):")
    checks = [
        ("slice within 2x of pareto_rank at N = 1e4", ratios.get(("slice", 10_000)), 2.0),
        ("quantity within 2x of pareto_rank at N = 1e4", ratios.get(("quantity", 10_000)), 2.0),
        ("block within 10x of pareto_rank at N = 1e4", ratios.get(("block", 10_000)), 10.0),
        (
            "quantity at N = 1e6 within 5x of argsort",
            q_ratio if args.million == 1_000_000 else None,
            5.0,
        ),
    ]
    for label, value, limit in checks:
        if value is None:
            print(f"  {label}: not measured in this run")
        else:
            print(f"  {label}: {value:.2f}x  {'ok' if value <= limit else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
