"""Serial vs process vs Ray evaluation of one GA generation's worth of genomes.

Evaluates the same batch (by default 100 quadrotor genomes with local refinement, one generation
of the paper's protocol) on the serial backend and on the process and Ray backends with 1 and 2
workers, checks that every backend returns bit-identical results, and prints the speed-up of each
against serial measured in the same run. A second table runs a batch of a zero-cost problem to
show the per-evaluation (and per-task) overhead of each backend.

Pool and cluster start-up are not timed (they happen once per run); each backend evaluates a
small warm-up batch first so that worker imports and problem transfer are not timed either.

Usage::

    python benchmarks/bench_backends.py                  # the quadrotor problem
    python benchmarks/bench_backends.py --toy            # a CPU-bound toy (no quadrotor code)
    python benchmarks/bench_backends.py --genomes 100 --repeats 3 --workers 1 2

Not part of the test suite; timings depend on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from evo.backends import make_backend
from evo.problem import EvaluationResult, GenomeLayout

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


class CpuToyProblem:
    """A CPU-bound stand-in: ``steps`` damped matrix-vector iterations per genome (~ms each)."""

    objective_names = ("f0", "f1")

    def __init__(self, n_genes: int = 30, steps: int = 4000) -> None:
        self.layout = GenomeLayout(n_genes, 8)
        rng = np.random.default_rng(12345)
        self.matrix = rng.standard_normal((n_genes, n_genes)) / n_genes
        self.steps = steps

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        out = np.empty((genes.shape[0], 2))
        for i, row in enumerate(genes):
            x = row / 255.0
            for _ in range(self.steps):
                x = np.tanh(self.matrix @ x + 0.1)
            out[i] = (float(x @ x), float(np.abs(x).sum()))
        return EvaluationResult(objectives=out)


class FreeProblem:
    """A zero-cost problem: what is left of a backend's time is its overhead."""

    objective_names = ("f0",)

    def __init__(self, n_genes: int = 30) -> None:
        self.layout = GenomeLayout(n_genes, 8)

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        return EvaluationResult(objectives=genes[:, :1].astype(np.float64))


def quadrotor_problem(max_nfev: int | None):
    """The identification problem on the paper's simulated trajectory, with refinement."""
    from problems.quadrotor.data import simulate_dataset
    from problems.quadrotor.problem import QuadrotorProblem

    kw = {"refine": True}
    if max_nfev is not None:
        kw["max_nfev"] = max_nfev
    return QuadrotorProblem.from_dataset(simulate_dataset("paper"), **kw)


def random_genes(layout: GenomeLayout, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(0, layout.max_value + 1, size=(n, layout.n_genes), dtype=np.int64)


def same(a: EvaluationResult, b: EvaluationResult) -> bool:
    genes_same = (a.genes is None and b.genes is None) or (
        a.genes is not None and b.genes is not None and np.array_equal(a.genes, b.genes)
    )
    return (
        genes_same
        and np.array_equal(a.objectives, b.objectives, equal_nan=True)
        and np.array_equal(a.failed, b.failed)
    )


def time_backend(name, workers, problem, genes, repeats):
    """(median seconds, result, n_tasks) of evaluating ``genes`` on a started, warmed backend."""
    backend = make_backend(name, workers=workers)
    try:
        backend.start(problem)
        backend.evaluate(genes[: max(1, 2 * backend.workers)])  # warm-up: imports, problem cache
        times, result = [], None
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = backend.evaluate(genes)
            times.append(time.perf_counter() - t0)
        n_tasks = 1 if name == "serial" else backend.workers * backend.batches_per_worker
        return statistics.median(times), result, n_tasks
    finally:
        backend.close()


def configurations(workers_list):
    yield "serial", None
    for name in ("process", "ray"):
        for w in workers_list:
            yield name, w


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--toy", action="store_true", help="CPU-bound toy instead of the quadrotor")
    p.add_argument("--genomes", type=int, default=100, help="genomes per generation")
    p.add_argument("--repeats", type=int, default=3, help="timed evaluations per backend")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--max-nfev", type=int, default=None, help="quadrotor refinement budget")
    p.add_argument("--overhead-genomes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    if args.toy:
        problem, label = CpuToyProblem(), "CPU-bound toy"
    else:
        problem, label = quadrotor_problem(args.max_nfev), "quadrotor (refine on)"
    genes = random_genes(problem.layout, args.genomes, args.seed)
    print(
        f"workload: {label}, {args.genomes} genomes, median of {args.repeats}; cpus={os.cpu_count()}"
    )

    base_t = None
    base = None
    print(f"{'backend':<10}{'workers':>8}{'seconds':>10}{'ms/eval':>10}{'speed-up':>10}  identical")
    for name, w in configurations(args.workers):
        t, res, _ = time_backend(name, w, problem, genes, args.repeats)
        if base is None:
            base_t, base = t, res
            n_failed = int(res.failed.sum())
        print(
            f"{name:<10}{(w or 1):>8}{t:>10.3f}{1e3 * t / len(genes):>10.2f}"
            f"{base_t / t:>9.2f}x  {'yes' if same(res, base) else 'NO'}"
        )
    print(f"(failed evaluations in the batch: {n_failed} of {len(genes)})")

    free = FreeProblem()
    fgenes = random_genes(free.layout, args.overhead_genomes, args.seed + 1)
    print(f"\noverhead: zero-cost problem, {args.overhead_genomes} genomes")
    print(f"{'backend':<10}{'workers':>8}{'ms/call':>10}{'us/eval':>10}{'ms/task':>10}")
    base_t = None
    for name, w in configurations(args.workers):
        t, _, n_tasks = time_backend(name, w, free, fgenes, args.repeats)
        base_t = t if base_t is None else base_t
        over = t - base_t
        print(
            f"{name:<10}{(w or 1):>8}{1e3 * t:>10.2f}{1e6 * over / len(fgenes):>10.2f}"
            f"{1e3 * over / n_tasks:>10.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
