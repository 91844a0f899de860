"""Serial vs process vs Ray evaluation of one GA generation's worth of genomes.

Evaluates the same batch (by default 100 quadrotor genomes with local refinement, one generation
of the paper's protocol) on the serial backend and on the process and Ray backends with 1 and 2
workers, checks that every backend returns bit-identical results, and prints the speed-up of each
against serial measured in the same run. A second table runs a batch of a zero-cost problem to
show the per-evaluation (and per-task) overhead of each backend.

Pool and cluster start-up are not timed (they happen once per run); each backend evaluates a
small warm-up batch first so that worker imports and problem transfer are not timed either.
All backends are started together and timed round-robin (best of ``--repeats``), so a change
in the machine's load during the run affects every backend alike; the Ray backends share one
private local Ray and differ in how many tasks they keep in flight.

Usage::

    python benchmarks/bench_backends.py                  # the quadrotor problem
    python benchmarks/bench_backends.py --toy            # a CPU-bound toy (no quadrotor code)
    python benchmarks/bench_backends.py --genomes 100 --repeats 3 --workers 1 2

Not part of the test suite; timings depend on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import os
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
    from problems.quadrotor.problem import QuadrotorProblem

    kw = {"refine": True}
    if max_nfev is not None:
        kw["max_nfev"] = max_nfev
    return QuadrotorProblem.paper(**kw)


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


def started_backends(workers_list, problem, warm_genes):
    """[(name, workers, backend)]: serial, then process and Ray with each worker count, started.

    The Ray backends share one private local Ray with ``max(workers_list)`` CPUs (the first Ray
    backend starts it and shuts it down when closed last); ``workers`` is how many tasks each
    keeps in flight.
    """
    out = [("serial", 1, make_backend("serial"))]
    for name in ("process", "ray"):
        for w in sorted(workers_list):
            out.append((name, w, make_backend(name, workers=w)))
    # the Ray backend with the most workers starts the shared private Ray
    for _, w, backend in sorted(out, key=lambda b: (b[0] != "ray", -b[1])):
        backend.start(problem)
        backend.evaluate(warm_genes[: max(1, 2 * w)])  # warm-up: imports, problem caches
    return out


def close_all(backends) -> None:
    """Close every backend, the one that started the shared Ray last."""
    owners = [b for b in backends if getattr(b[2], "_owns_ray", False)]
    for _, _, backend in [b for b in backends if b not in owners] + owners:
        backend.close()


def time_all(backends, genes, repeats):
    """Best-of-``repeats`` seconds per backend, measured round-robin so load drifts hit all."""
    best = [float("inf")] * len(backends)
    results = [None] * len(backends)
    for _ in range(repeats):
        for i, (_, _, backend) in enumerate(backends):
            t0 = time.perf_counter()
            results[i] = backend.evaluate(genes)
            best[i] = min(best[i], time.perf_counter() - t0)
    return best, results


def free_core_ratio(n: int = 40) -> float:
    """Speed-up of 2 worker processes over serial on the CPU-bound toy: the parallel capacity
    the machine has left right now (other load on the cores bounds every backend's speed-up)."""
    problem = CpuToyProblem(steps=1500)
    genes = random_genes(problem.layout, n, seed=99)
    backends = [
        ("serial", 1, make_backend("serial")),
        ("process", 2, make_backend("process", workers=2)),
    ]
    for _, w, backend in backends:
        backend.start(problem)
        backend.evaluate(genes[: 2 * w])
    try:
        times, _ = time_all(backends, genes, repeats=3)
    finally:
        close_all(backends)
    return times[0] / times[1]


def n_tasks(name: str, backend) -> int:
    return 1 if name == "serial" else backend.workers * backend.batches_per_worker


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
        f"workload: {label}, {args.genomes} genomes, best of {args.repeats}; cpus={os.cpu_count()}"
    )

    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(
        f"free-core check: {free_core_ratio():.2f}x (CPU toy on 2 processes vs serial; ~2 on an idle 2-core machine)"
    )
    backends = started_backends(args.workers, problem, genes)
    try:
        times, results = time_all(backends, genes, args.repeats)
    finally:
        close_all(backends)
    print(f"{'backend':<10}{'workers':>8}{'seconds':>10}{'ms/eval':>10}{'speed-up':>10}  identical")
    for (name, w, _), t, res in zip(backends, times, results, strict=True):
        print(
            f"{name:<10}{w:>8}{t:>10.3f}{1e3 * t / len(genes):>10.2f}"
            f"{times[0] / t:>9.2f}x  {'yes' if same(res, results[0]) else 'NO'}"
        )
    print(f"(failed evaluations in the batch: {int(results[0].failed.sum())} of {len(genes)})")

    free = FreeProblem()
    fgenes = random_genes(free.layout, args.overhead_genomes, args.seed + 1)
    print(f"\noverhead: zero-cost problem, {args.overhead_genomes} genomes, best of {args.repeats}")
    print(f"{'backend':<10}{'workers':>8}{'ms/call':>10}{'us/eval':>10}{'ms/task':>10}")
    backends = started_backends(args.workers, free, fgenes)
    try:
        times, _ = time_all(backends, fgenes, args.repeats)
    finally:
        close_all(backends)
    for (name, w, backend), t in zip(backends, times, strict=True):
        over = t - times[0]
        print(
            f"{name:<10}{w:>8}{1e3 * t:>10.2f}{1e6 * over / len(fgenes):>10.2f}"
            f"{1e3 * over / n_tasks(name, backend):>10.2f}"
        )
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"free-core check after: {free_core_ratio():.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
