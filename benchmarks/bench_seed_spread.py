"""Seed spread and run-length drift of the default identification (issue 24's stability target).

For each case and seed, one GA run of the smooth-class method
(:class:`~problems.quadrotor.smooth_ga.SmoothGA`, the ``nemes2016`` preset) is stepped to every
generation count of ``--generations``; at each, the final model is chosen and refitted as
``identify`` does and judged on the case's test window (never used for fitting or selection).
A run to 50 generations passes through generation 10 exactly, so one run gives both rows.

Prints per case and generation count the median and worst test error over the seeds and the
worst / median ratio (target: <= 1.5), and the ratio of the medians at the longest and the
shortest run (target: <= 1).

    python -m benchmarks.bench_seed_spread [--cases ...] [--seeds 0 1 2 3 4]
        [--generations 10 50] [--csv PATH]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import pandas as pd
from threadpoolctl import threadpool_limits

from evo.atomic import atomic_write
from evo.config import preset
from evo.engine import Engine
from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
from problems.quadrotor.cases import get_case
from problems.quadrotor.smooth_ga import SmoothGA

#: The three cases of the stability target: noisy unequal inertias, a small airframe, wide angles.
DEFAULT_CASES = ("unequal-sines-noisy", "small-sines-noisy", "unequal-wide")


def seed_rows(case_name: str, seeds: list[int], generations: list[int]) -> list[dict]:
    """One row per (seed, generation count): test error, D(q) error, the nested choice."""
    case = get_case(case_name)
    train, test = case.datasets()
    grid = inertia_grid(train)
    sga = SmoothGA.build(train, source=case.name)
    engines = {
        seed: Engine(
            problem=sga.problem,
            config=preset("nemes2016"),
            seed=seed,
            initial_genes=sga.initial_genes,
        )  # fmt: skip
        for seed in seeds
    }
    rows = []
    try:  # every seed at the shortest run first, so a partial run still gives a spread
        for g in sorted(generations):
            for seed, engine in engines.items():
                while engine.generation < g:
                    engine.step()
                rows.append(_row(case, sga, engine.result(), seed, g, test, grid))
    finally:
        for engine in engines.values():
            engine.close()
    return rows


def _row(case, sga: SmoothGA, run, seed: int, g: int, test, grid) -> dict:
    final = sga.final_model(run.front_genes, run.front_objectives)
    nested = final.selection["nested"]
    row = {
        "case": case.name,
        "seed": seed,
        "generations": g,
        "test_relative_rms": torque_errors(final.model, test).relative_rms,
        "worst_scaled": inertia_errors(final.model, case.params, grid).worst_scaled,
        "chosen": nested["chosen"],
        "ga_outer_mse": nested.get("ga", {}).get("outer_mse"),
        "class_search_outer_mse": nested["class_search"]["outer_mse"],
        "evaluations": run.evaluations,
        "wall_seconds": run.wall_seconds,
    }
    print(
        f"{case.name} seed {seed} gen {g}: test {100 * row['test_relative_rms']:.3g} %, "
        f"chosen {nested['chosen']}, {run.wall_seconds:.0f} s",
        flush=True,
    )
    return row


def summary_table(rows: list[dict]) -> str:
    """Markdown: per case and generation count the median and worst test error."""
    df = pd.DataFrame(rows)
    lines = [
        "| case | generations | median test % | worst test % | worst / median | GA chosen | "
        "median / median at fewest |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, part in df.groupby("case", sort=False):
        first = None
        for g, at in part.groupby("generations"):
            errs = at["test_relative_rms"].tolist()
            med = statistics.median(errs)
            first = med if first is None else first
            lines.append(
                f"| {case} | {g} | {100 * med:.3g} | {100 * max(errs):.3g} | "
                f"{max(errs) / med:.3g} | {int((at['chosen'] == 'ga').sum())}/{len(at)} | "
                f"{med / first:.3g} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(DEFAULT_CASES))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--generations", type=int, nargs="+", default=[10, 50])
    ap.add_argument("--csv", type=Path, default=None, help="write every row to this CSV file")
    args = ap.parse_args(argv)
    rows = []
    with threadpool_limits(1):
        for name in args.cases:
            rows += seed_rows(name, args.seeds, args.generations)
            if args.csv is not None:
                text = pd.DataFrame(rows).to_csv(index=False)
                atomic_write(args.csv, lambda fh, text=text: fh.write(text.encode()))
    print(summary_table(rows))


if __name__ == "__main__":
    main()
