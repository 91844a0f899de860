"""``python -m experiments.ablation``: rankers x problems x seeds, with significance tests.

Every cell runs the ``nemes2016`` GA preset with one ranker changed, on one problem, for each
seed, and records: the hypervolume of the final non-dominated set (problems with a reference
point), the problem's score (:mod:`experiments._problems`: log10 best MSE for the quadrotor, log10
hypervolume gap for the benchmarks), the best MSE (quadrotor), the evaluations needed to reach the
problem's target score (``inf`` when never reached), and wall time. The table gives median [IQR]
per cell and the two-sided Mann-Whitney U p-value of each ranker against quantity-dominance
(``scipy.stats.mannwhitneyu``).

Writes to ``--out`` (default ``results/ablation``): ``ablation.md``, ``ablation.csv`` (the table),
``ablation.parquet`` (one row per run), ``convergence.parquet`` (score per generation and run)
and ``convergence_<problem>.png`` (median score against evaluations with an IQR band).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from experiments._cli import ArgumentParser, UserError, positive_float, positive_int, run_main
from experiments._parallel import map_tasks
from experiments._problems import PROBLEM_NAMES, make_problem, score, score_name
from experiments._results import atomic_write_figure, atomic_write_parquet, atomic_write_text

__all__ = ["RANKER_NAMES", "TARGETS", "run_cell", "summarise", "main"]

DEFAULT_OUT = Path("results") / "ablation"
RANKER_NAMES = ("block", "slice", "quantity", "weighted-sum")
BASELINE = "quantity"

#: Target score per problem for "evaluations to reach a target": the paper's MSE for the quadrotor
#: (log10 5e-7); half the true front's hypervolume (a gap of 0.5) for the benchmarks.
TARGETS = {"quadrotor": math.log10(5e-7)} | {
    name: 0.5 for name in PROBLEM_NAMES if name != "quadrotor"
}

#: Generations per run when ``--generations`` is not given: the paper's 50 for the quadrotor;
#: 200 for the benchmarks, whose 480-bit genomes need more than 50 generations of the paper's
#: settings to get near their fronts.
DEFAULT_GENERATIONS = {"quadrotor": 50} | {
    name: 200 for name in PROBLEM_NAMES if name != "quadrotor"
}

METRICS = ("score", "hypervolume", "best_mse", "evaluations_to_target", "wall_seconds")


def run_cell(
    problem_name: str,
    ranker: str,
    seed: int,
    generations: int,
    dt: float = 0.01,
    refine: bool = True,
) -> dict:
    """One GA run; returns the run's metrics and its convergence trace."""
    import evo
    from evo.config import Termination, preset

    options = {"dt": dt, "refine": refine} if problem_name == "quadrotor" else {}
    problem = make_problem(problem_name, options)
    config = preset("nemes2016").replace(ranker=ranker)
    trace: list[tuple[int, int, float]] = []

    def record(report):
        trace.append(
            (
                int(report.generation),
                int(report.evaluations),
                score(problem_name, problem, report.front_objectives),
            )
        )

    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=config,
        termination=Termination(generations=generations),
        seed=seed,
        callbacks=[record],
    )
    wall = time.perf_counter() - start
    front = np.asarray(result.front_objectives)
    ref = getattr(problem, "reference_point", None)
    hv = float(problem.hypervolume(front)) if ref is not None else math.nan
    target = TARGETS[problem_name]
    reached = [e for _, e, s in trace if s <= target]
    best_mse = math.nan
    if problem_name == "quadrotor":
        finite = front[np.all(np.isfinite(front), axis=1)]
        best_mse = float(finite[:, 0].min()) if len(finite) else math.nan
    return {
        "problem": problem_name,
        "ranker": ranker,
        "seed": seed,
        "generations": int(result.generations),
        "evaluations": int(result.evaluations),
        "score": score(problem_name, problem, front),
        "hypervolume": hv,
        "best_mse": best_mse,
        "evaluations_to_target": float(reached[0]) if reached else math.inf,
        "wall_seconds": wall,
        "population_digest": result.population_digest(),
        "trace": trace,
    }


def _iqr_text(values: np.ndarray) -> str:
    v = values[~np.isnan(values)]
    if v.size == 0:
        return "n/a"
    q1, med, q3 = _percentiles(v, [25, 50, 75])
    return f"{_fmt(med)} [{_fmt(q1)}, {_fmt(q3)}]"


def _percentiles(values: np.ndarray, q) -> np.ndarray:
    """Linear-interpolation percentiles that treat +-inf as values (any interpolation touching
    an infinite sample is infinite), e.g. "never reached the target"."""
    big = np.finfo(float).max / 8
    finite = np.where(np.isinf(values), np.sign(values) * big, values)
    out = np.percentile(finite, q)
    infinite = np.abs(out) >= big * 1e-9
    out[infinite] = np.sign(out[infinite]) * np.inf
    return out


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf"
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.2e}"
    return f"{x:.4g}"


def summarise(runs, rankers: Sequence[str]):
    """The table: one row per (problem, metric), one median [IQR] column and one p column per ranker."""
    import pandas as pd
    from scipy.stats import mannwhitneyu

    rows = []
    for problem in dict.fromkeys(runs["problem"]):
        sub = runs[runs["problem"] == problem]
        for metric in METRICS:
            values = {r: sub.loc[sub["ranker"] == r, metric].to_numpy(float) for r in rankers}
            if all(np.all(np.isnan(v)) for v in values.values()):
                continue
            row = {"problem": problem, "metric": metric}
            for r in rankers:
                row[r] = _iqr_text(values[r])
                row[f"p_{r}"] = math.nan
                base = values.get(BASELINE)
                if r != BASELINE and base is not None:
                    a, b = values[r][~np.isnan(values[r])], base[~np.isnan(base)]
                    if a.size and b.size and not (np.all(a == a[0]) and np.all(b == a[0])):
                        row[f"p_{r}"] = float(mannwhitneyu(a, b, alternative="two-sided").pvalue)
                    elif a.size and b.size:
                        row[f"p_{r}"] = 1.0
            rows.append(row)
    return pd.DataFrame(rows)


def _markdown(table, rankers: Sequence[str], args, runs) -> str:
    lines = [
        "# Ranker ablation",
        "",
        f"Command: `{_command(args)}`",
        "",
        f"nemes2016 preset with the ranker changed; {args.seeds} seeds per cell; generations: "
        + ", ".join(f"{p}: {_generations(args, p)}" for p in dict.fromkeys(runs["problem"]))
        + ". Cells: median [IQR]; p: two-sided Mann-Whitney U against "
        f"`{BASELINE}` (quantity-dominance). Lower is better for every metric except hypervolume.",
        "Score: "
        + "; ".join(f"{p}: {score_name(p)}" for p in dict.fromkeys(runs["problem"]))
        + ".",
        "evaluations_to_target: evaluations until the score reached "
        + ", ".join(f"{p}: {TARGETS[p]:.2f}" for p in dict.fromkeys(runs["problem"]))
        + " (inf: never).",
        "",
    ]
    cols = ["problem", "metric"] + [
        c for r in rankers for c in (r, f"p_{r}") if c != f"p_{BASELINE}"
    ]
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for _, row in table.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            if c.startswith("p_"):
                v = "" if v != v else f"{v:.3g}"
            cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _generations(args, problem: str) -> int:
    return args.generations if args.generations is not None else DEFAULT_GENERATIONS[problem]


def _command(args) -> str:
    parts = ["python -m experiments.ablation", f"--seeds {args.seeds}"]
    if args.generations is not None:
        parts.append(f"--generations {args.generations}")
    parts.append("--problems " + " ".join(args.problems))
    parts.append("--rankers " + " ".join(args.rankers))
    if args.no_refine:
        parts.append("--no-refine")
    return " ".join(parts)


def _plots(conv, out: Path, rankers: Sequence[str]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for problem in dict.fromkeys(conv["problem"]):
        fig, ax = plt.subplots(figsize=(6, 4))
        for r in rankers:
            sub = conv[(conv["problem"] == problem) & (conv["ranker"] == r)]
            if sub.empty:
                continue
            g = sub.groupby("generation")
            evals = g["evaluations"].median()
            q = g["score"].quantile([0.25, 0.5, 0.75]).unstack()
            q = q.replace([np.inf, -np.inf], np.nan)
            ax.plot(evals.to_numpy(), q[0.5].to_numpy(), label=r)
            ax.fill_between(evals.to_numpy(), q[0.25].to_numpy(), q[0.75].to_numpy(), alpha=0.2)
        ax.set_xlabel("evaluations (median over seeds)")
        ax.set_ylabel(score_name(problem))
        ax.set_title(f"{problem}: median and IQR over seeds")
        ax.legend()
        fig.tight_layout()
        path = atomic_write_figure(fig, out / f"convergence_{problem}.png")
        plt.close(fig)
        paths.append(path)
    return paths


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m experiments.ablation",
        description="Ranker ablation: rankers x problems x seeds with the nemes2016 preset.",
    )
    p.add_argument("--seeds", type=positive_int, default=10, help="seeds per cell (0..N-1)")
    p.add_argument(
        "--generations",
        type=positive_int,
        default=None,
        help="generations per run (default: 50 for the quadrotor, 200 for the benchmarks)",
    )
    p.add_argument(
        "--problems",
        nargs="+",
        default=list(PROBLEM_NAMES),
        metavar="PROBLEM",
        help=f"problems, from {list(PROBLEM_NAMES)}",
    )
    p.add_argument(
        "--rankers",
        nargs="+",
        default=list(RANKER_NAMES),
        metavar="RANKER",
        help=f"rankers, from {list(RANKER_NAMES)}",
    )
    p.add_argument(
        "--dt", type=positive_float, default=0.01, help="sample time of the quadrotor data, s"
    )
    p.add_argument(
        "--no-refine",
        action="store_true",
        help="quadrotor: score chromosomes by least squares only (about 10x cheaper)",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    p.add_argument(
        "--backend",
        choices=["serial", "process", "ray"],
        default="ray",
        help="how runs are distributed (each run evaluates serially)",
    )
    p.add_argument("--workers", type=positive_int, default=2, help="parallel runs")
    p.add_argument("--ray-address", default=None, help="Ray cluster address (default: local Ray)")
    return p


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    args = build_parser().parse_args(argv)
    for name in args.problems:
        if name not in PROBLEM_NAMES:
            raise UserError(f"--problems: unknown problem {name!r}; valid: {list(PROBLEM_NAMES)}")
    for name in args.rankers:
        if name not in RANKER_NAMES:
            raise UserError(f"--rankers: unknown ranker {name!r}; valid: {list(RANKER_NAMES)}")
    rankers = list(dict.fromkeys(args.rankers))
    if BASELINE not in rankers:
        rankers.append(BASELINE)
    cells = [
        (problem, ranker, seed, _generations(args, problem), args.dt, not args.no_refine)
        for problem in dict.fromkeys(args.problems)
        for ranker in rankers
        for seed in range(args.seeds)
    ]
    print(
        f"ablation: {len(cells)} runs ({len(args.problems)} problems x {len(rankers)} rankers x "
        f"{args.seeds} seeds) on {1 if args.backend == 'serial' else args.workers} "
        f"{args.backend} worker(s)",
        flush=True,
    )
    start = time.perf_counter()
    results = _map_cells(cells, args)
    runs = pd.DataFrame([{k: v for k, v in r.items() if k != "trace"} for r in results])
    conv = pd.DataFrame(
        [
            {
                "problem": r["problem"],
                "ranker": r["ranker"],
                "seed": r["seed"],
                "generation": g,
                "evaluations": e,
                "score": s,
            }
            for r in results
            for g, e, s in r["trace"]
        ]
    )
    table = summarise(runs, rankers)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_parquet(runs, out / "ablation.parquet")
    atomic_write_parquet(conv, out / "convergence.parquet")
    atomic_write_text(table.to_csv(index=False), out / "ablation.csv")
    md = _markdown(table, rankers, args, runs)
    atomic_write_text(md, out / "ablation.md")
    _plots(conv, out, rankers)
    print(md)
    print(f"{len(cells)} runs in {time.perf_counter() - start:.1f} s; outputs in {out}/")
    return 0


def _map_cells(cells, args) -> list[dict]:
    """Run every cell, one per task (a run takes from a fraction of a second to minutes; a task
    costs ~5 ms), reporting each as it finishes; results in the order of ``cells``."""
    start = time.perf_counter()
    finished = 0

    def progress(_index, r) -> None:
        nonlocal finished
        finished += 1
        elapsed = time.perf_counter() - start
        left = elapsed / finished * (len(cells) - finished)
        print(
            f"[{finished}/{len(cells)}] {r['problem']} {r['ranker']} seed {r['seed']}: "
            f"score {r['score']:.4g} ({r['wall_seconds']:.1f} s; "
            f"{elapsed:.0f} s elapsed, ~{left:.0f} s left)",
            flush=True,
        )

    backend = "serial" if args.workers == 1 else args.backend
    return map_tasks(run_cell, cells, backend, args.workers, args.ray_address, on_result=progress)


if __name__ == "__main__":
    run_main(main)
