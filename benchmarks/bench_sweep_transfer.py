"""Does a sweep earn its keep? Its best configuration against the presets, on cases it never saw.

Reads a sweep's ``best.json`` (``python -m experiments.sweep`` writes it; default
``results/sweep/ga-quadrotor/best.json``) and runs, at the sweep's budget and generation cap,

* the sweep's best configuration (its GA configuration and refinement options),
* the ``nemes2016`` preset (the sweep's default configuration: refinement on, ``max_nfev`` 4),
* the engine's recommended ``general`` preset (same refinement),

on identification cases *not used for tuning* (default ``unequal-wide``: the same inertias under
another excitation; ``small-sines-noisy``: another inertia set), for several GA seeds. Each run's
model is what ``identify`` delivers (the nested final choice, refitted), judged on the case's
test window (:func:`experiments._sweep_verdict.judge_configuration`); the presets run with
the tuned method's defaults (``problem_options.method`` of ``best.json``; ``smooth-ga`` for
older studies), the best configuration with its own method fields. The sweep's
own verdict does the paired test on fresh seeds; this script compares with ``general`` too. Printed: per case and configuration the mean and
per-seed test-window error, the D(q) error, the held-out score, and the ratio of the mean test
error to each preset's; then how the sweep's best value fell with the number of trials.

Run: ``python -m benchmarks.bench_sweep_transfer [--best-json PATH] [--cases ...] [--seeds 0 1 2]
[--workers 2] [--rows runs.csv] [--only nemes2016 general]`` (``--rows`` keeps every run's row and
reuses it, so the presets' runs can be made with ``--only`` while the sweep is still running).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from evo.atomic import atomic_write
from evo.config import GAConfig, preset
from experiments._sweep_method import METHOD_PARAMS, default_method_params
from experiments._sweep_verdict import judge_configuration
from problems.quadrotor.scoring import MAX_NFEV

DEFAULT_BEST = Path("results") / "sweep" / "ga-quadrotor" / "best.json"
DEFAULT_CASES = ("unequal-wide", "small-sines-noisy")
PRESET_TUNED = {"refine": True, "max_nfev": MAX_NFEV}  # QuadrotorProblem's defaults


def sweep_method(best: dict) -> str:
    """The GA method the sweep tuned (older studies: ``smooth-ga``)."""
    return str(best.get("problem_options", {}).get("method", "smooth-ga"))


def configurations(best: dict) -> dict[str, tuple[GAConfig, dict]]:
    """``{name: (GAConfig, problem options)}`` of the compared configurations."""
    keep = ("refine", "max_nfev", *METHOD_PARAMS)
    tuned = {k: v for k, v in best["best_params"].items() if k in keep}
    method = sweep_method(best)
    refinement = PRESET_TUNED if method == "smooth-ga" else {}
    preset_options = {**refinement, **default_method_params(method)}
    return {
        f"best (sweep trial {best['best_trial']})": (
            GAConfig.from_dict(best["best_config"]),
            tuned,
        ),
        "nemes2016": (preset("nemes2016"), dict(preset_options)),
        "general": (preset("general"), dict(preset_options)),
    }


def _run(
    case: str, name: str, config: dict, tuned: dict, generations, budget, seed, method
) -> dict:
    """One run (``config`` as a dict: GAConfig holds read-only mappings, which do not pickle)."""
    with threadpool_limits(1):
        (row,) = judge_configuration(case, name, config, tuned, generations, budget, [seed], method)
    return {
        "case": case,
        "config": name,
        "seed": seed,
        "test": row["test"],
        "inertia": row["inertia"],
        "holdout": row["value"],
        "seconds": row["seconds"],
    }


def _known_rows(path: Path | None, budget: int, generations: int) -> dict:
    """Rows of an earlier run with the same budget and generations, keyed by (case, config, seed)."""
    if path is None or not path.exists():
        return {}
    import pandas as pd

    table = pd.read_csv(path)
    same = table[(table["budget"] == budget) & (table["generations"] == generations)]
    return {(r["case"], r["config"], int(r["seed"])): r for r in same.to_dict("records")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--best-json", type=Path, default=DEFAULT_BEST, help="the sweep's best.json")
    ap.add_argument("--cases", nargs="+", default=list(DEFAULT_CASES), help="cases to test on")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="GA seeds")
    ap.add_argument("--workers", type=int, default=2, help="runs in parallel (processes)")
    ap.add_argument(
        "--rows",
        type=Path,
        default=None,
        help="CSV of per-run rows: rows already in it (same case, configuration, seed, budget "
        "and generations) are reused, new ones are added",
    )
    ap.add_argument(
        "--only",
        nargs="+",
        default=None,
        metavar="NAME",
        help="run only these configurations (best, nemes2016, general); with --rows, to "
        "compute the presets' runs before the sweep has finished",
    )
    args = ap.parse_args(argv)
    best = json.loads(args.best_json.read_text())
    if "best_config" not in best:
        ap.error(f"{args.best_json} has no best trial (a single-objective study with results)")
    tuned_case = best.get("problem_options", {}).get("case")
    if tuned_case in args.cases:
        ap.error(f"--cases: {tuned_case} is the case the sweep was tuned on")
    generations, budget = best["generations"], best["budget"]
    configs = configurations(best)
    known = _known_rows(args.rows, budget, generations)
    wanted = [
        (case, name, config.to_dict(), tuned, generations, budget, seed, sweep_method(best))
        for case in args.cases
        for name, (config, tuned) in configs.items()
        for seed in args.seeds
        if args.only is None or name.split(" ")[0] in args.only
    ]
    calls = [c for c in wanted if (c[0], c[1], c[6]) not in known]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        new = list(pool.map(_run, *zip(*calls, strict=True))) if calls else []
    for r in new:
        known[(r["case"], r["config"], r["seed"])] = {
            **r,
            "budget": budget,
            "generations": generations,
        }
    if args.rows is not None:
        import pandas as pd

        table = pd.DataFrame(list(known.values()))
        atomic_write(args.rows, lambda fh: table.to_csv(fh, index=False))
    rows = [known[(c[0], c[1], c[6])] for c in wanted]
    if args.only is not None:
        print(f"{len(new)} runs computed (--only {' '.join(args.only)}); rows in {args.rows}")
        return 0
    print(
        f"sweep {args.best_json} (tuned on {tuned_case}, {best['n_trials']} trials); "
        f"budget {budget} evaluations, at most {generations} generations, seeds {args.seeds}; "
        f"{len(new)} runs computed in {time.perf_counter() - start:.0f} s on {args.workers} "
        f"processes ({len(rows) - len(new)} reused from --rows)"
    )
    print(
        "test = relative RMS torque error on the case's test window (%); D(q) = worst entry's "
        "max |D - J| / max |J| (%); held-out = log10 outer-part MSE of the nested choice (what "
        "the sweep minimises)\n"
    )
    header = (
        "| case | configuration | mean test % | test % per seed | mean D(q) % | mean held-out | "
        "test / nemes2016 | test / general | seeds better than nemes2016 |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for case in args.cases:
        by = {n: [r for r in rows if r["case"] == case and r["config"] == n] for n in configs}
        mean = {n: float(np.mean([r["test"] for r in v])) for n, v in by.items()}
        for name, runs in by.items():
            wins = sum(r["test"] < q["test"] for r, q in zip(runs, by["nemes2016"], strict=True))
            print(
                f"| {case} | {name} | {100 * mean[name]:.3g} | "
                + ", ".join(f"{100 * r['test']:.3g}" for r in runs)
                + f" | {100 * np.mean([r['inertia'] for r in runs]):.3g} | "
                f"{np.mean([r['holdout'] for r in runs]):.4f} | "
                f"{mean[name] / mean['nemes2016']:.3g} | {mean[name] / mean['general']:.3g} | "
                f"{wins}/{len(runs)} |"
            )
    curve = best.get("best_so_far", [])
    if curve:
        print("\nbest value of the sweep after k finished trials (log10 nested-choice MSE):")
        print("| k | " + " | ".join(str(int(k)) for k, _ in curve) + " |")
        print("|---|" + "---|" * len(curve))
        print("| best | " + " | ".join(f"{v:.4f}" for _, v in curve) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
