"""The engine's presets beside pymoo's algorithms on the standard suite (search quality, cost).

In one process per task, at a fixed evaluation budget (default 10,000) and over several seeds
(default 5), runs pymoo 0.6's NSGA-II, SMS-EMOA, NSGA-III and MOEA/D (documented defaults)
and the engine's presets on the same pymoo problem objects (:mod:`benchmarks.suite`): ZDT1-4,
6; DTLZ1-4, 7 at 3 objectives; DTLZ2 and DTLZ4 at 5 and 8; constrained BNH, TNK, OSY,
C1-DTLZ1, C2-DTLZ2, C3-DTLZ4. The engine searches 16-bit Gray-coded genes decoded onto the
bounds (:class:`problems.benchmarks.pymoo_adapter.PymooProblem`), the constraints as its
``violation``. Scores are hypervolume ratios over the locally computed true front's
(:mod:`problems.benchmarks.fronts`), feasible points only.

Every run is appended to ``OUT/runs.jsonl`` (a rerun skips the runs already there, so the suite
can be run in parts); the table of medians is written to ``OUT/table.md`` and one anytime
figure per problem (median HV ratio against evaluations) to ``OUT/anytime-<problem>.png``.
Per problem it prints the median HV ratio of each method, the best pymoo algorithm, and the
acceptance of the preset judged for the problem's class (``--preset``, default ``general``,
on 2-3 objectives; ``--preset-many``, ``general-many``, on 5 or more; ``--preset-constrained``,
``general-constrained``, with constraints): its median HV ratio >= the best pymoo
algorithm's, and its wall time per evaluation <= 1.5 x pymoo NSGA-II's. The wall ratio is the median over ``--timing-seeds``
pairs of runs made back to back in one process (the preset and pymoo NSGA-II, alternating
which goes first), so that both see the same machine load.

``--peers-from 10000`` runs, per problem, only pymoo NSGA-II and the pymoo algorithm that was
best at 10,000 evaluations in the run log (the 50,000-evaluation table costs less so).

``--rankers`` adds the ranker check: quantity dominance and the weighted sum with clearing
(``nsga2`` with the ranker and diversity replaced) against ``general`` on DTLZ2 (3 objectives).

Run: ``python -m benchmarks.bench_engine [--problems zdt1 osy] [--seeds 5]
[--evaluations 10000] [--out results/bench_engine] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from benchmarks.suite import (
    PYMOO_ALGORITHMS,
    SUITE,
    Scorer,
    median,
    run_engine,
    run_pymoo,
    wall_per_evaluation,
)
from evo.config import PRESETS

RANKER_ARMS = {
    "quantity+clearing": {"ranker": "quantity", "diversity": "clearing"},
    "weighted-sum+clearing": {"ranker": "weighted-sum", "diversity": "clearing"},
    "quantity+crowding": {"ranker": "quantity", "diversity": "crowding"},
    "weighted-sum+crowding": {"ranker": "weighted-sum", "diversity": "crowding"},
}


def _task(args: tuple) -> dict:
    key, method, seed, evaluations, sms_limit = args
    spec = SUITE[key]
    scorer = Scorer(spec)
    if method.startswith("timing:"):  # the preset and pymoo NSGA-II back to back, one process
        preset_name = method.split(":", 1)[1]
        pair = [
            lambda: run_pymoo(spec, "nsga2", evaluations, seed, scorer),
            lambda: run_engine(spec, preset_name, evaluations, seed, scorer),
        ]
        order = pair if seed % 2 else pair[::-1]  # alternate who goes first
        first, second = (run() for run in order)
        pymoo_run, preset_run = (first, second) if seed % 2 else (second, first)
        out = {
            "hv": preset_run["hv"],
            "wall": preset_run["wall"],
            "evaluations": preset_run["evaluations"],
            "curve": [],
            "wall_ratio": wall_per_evaluation(preset_run) / wall_per_evaluation(pymoo_run),
        }
    elif method.startswith("pymoo:"):
        name = method.split(":", 1)[1]
        limit = sms_limit if name == "sms-emoa" else None
        out = run_pymoo(spec, name, evaluations, seed, scorer, time_limit=limit)
    elif method.startswith("ranker:"):
        from evo.config import preset

        config = preset("nsga2").replace(crossover_rate=1.0, **RANKER_ARMS[method.split(":", 1)[1]])
        out = run_engine(spec, config, evaluations, seed, scorer)
    else:
        out = run_engine(spec, method, evaluations, seed, scorer)
    return {"problem": key, "method": method, "seed": seed, "budget": evaluations, **out}


def _load(path: Path) -> list[dict]:
    if not path.exists():
        return []
    runs, seen = [], set()
    for line in path.read_text().splitlines():
        if line.strip():
            run = json.loads(line)
            key = (run["problem"], run["method"], run["seed"], run["budget"])
            if key not in seen:  # a run done twice (two commands on one log) counts once
                seen.add(key)
                runs.append(run)
    return runs


def _summary(runs: list[dict], key: str, method: str, budget: int) -> dict | None:
    mine = [
        r for r in runs if r["problem"] == key and r["method"] == method and r["budget"] == budget
    ]
    if not mine:
        return None
    out = {
        "hv": median(r["hv"] for r in mine),
        "hv_min": min(r["hv"] for r in mine),
        "wall_per_eval": median(wall_per_evaluation(r) for r in mine),
        "evaluations": median(r["evaluations"] for r in mine),
        "seeds": len(mine),
        "curve": np.median(np.array([[p[1] for p in r["curve"]] for r in mine]), axis=0).tolist()
        if all(len(r["curve"]) == len(mine[0]["curve"]) for r in mine)
        else None,
        "marks": [p[0] for p in mine[0]["curve"]],
    }
    if out["curve"] is not None:  # a run stopped early (SMS-EMOA's time limit) ends its curve
        reached = out["evaluations"] + budget / 10
        kept = [j for j, mark in enumerate(out["marks"]) if mark <= reached]
        out["curve"] = [out["curve"][j] for j in kept]
        out["marks"] = [out["marks"][j] for j in kept]
    return out


def _plot(out: Path, key: str, summaries: dict[str, dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for method, s in summaries.items():
        if s and s["curve"]:
            style = "--" if method.startswith("pymoo:") else "-"
            ax.plot(s["marks"], s["curve"], style, marker="o", ms=3, label=method)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("HV ratio (median over seeds)")
    ax.set_title(key)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = out / f".anytime-{key}.png.tmp"
    fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    os.replace(tmp, out / f"anytime-{key}.png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", nargs="+", default=list(SUITE), choices=list(SUITE))
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1..N per problem and method")
    parser.add_argument("--evaluations", type=int, default=10_000, help="evaluation budget")
    parser.add_argument(
        "--presets",
        nargs="*",
        default=["general", "general-many", "nsga2"],
        choices=sorted(PRESETS),
    )
    parser.add_argument("--preset", default="general", help="the preset judged on 2-3 objectives")
    parser.add_argument(
        "--preset-many", default="general-many", help="the preset judged on 5+ objectives"
    )
    parser.add_argument(
        "--preset-constrained",
        default="general-constrained",
        help="the preset judged on problems with constraints",
    )
    parser.add_argument(
        "--pymoo", nargs="*", default=list(PYMOO_ALGORITHMS), choices=PYMOO_ALGORITHMS
    )
    parser.add_argument(
        "--sms-time-limit", type=float, default=60.0, help="seconds per SMS-EMOA run"
    )
    parser.add_argument(
        "--peers-from",
        type=int,
        default=None,
        metavar="BUDGET",
        help="run only pymoo NSGA-II and the best pymoo algorithm at BUDGET evaluations "
        "(from the run log) on each problem",
    )
    parser.add_argument("--rankers", action="store_true", help="also the ranker check on DTLZ2")
    parser.add_argument(
        "--timing-seeds",
        type=int,
        default=3,
        help="runs of --preset and pymoo NSGA-II back to back in one process per problem, "
        "for the wall-per-evaluation ratio (0: compare the separate runs' medians)",
    )
    parser.add_argument("--workers", type=int, default=1, help="runs in parallel (processes)")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: the table and figures from the runs already in the log",
    )
    parser.add_argument("--out", type=Path, default=Path("results/bench_engine"))
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.evaluations < 100 or args.workers < 1:
        parser.error("--seeds and --workers must be >= 1 and --evaluations >= 100")
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "runs.jsonl"
    runs = _load(log)
    done = {(r["problem"], r["method"], r["seed"], r["budget"]) for r in runs}
    tasks = [
        (key, method, seed, args.evaluations, args.sms_time_limit)
        for key in args.problems
        for method in _methods(args, key, runs)
        for seed in range(1, args.seeds + 1)
        # pymoo's MOEA/D refuses constrained problems; one generation of SMS-EMOA's exact
        # contributions at 8 objectives took 11 minutes (200 evaluations in 642 s)
        if not (method == "pymoo:moead" and SUITE[key].kind == "constrained")
        and not (method == "pymoo:sms-emoa" and SUITE[key].n_obj >= 8)
    ]
    tasks += [
        (key, f"timing:{judged(args, key)}", seed, args.evaluations, None)
        for key in args.problems
        for seed in range(1, args.timing_seeds + 1)
    ]
    if args.rankers:
        tasks += [
            ("dtlz2-3", f"ranker:{arm}", seed, args.evaluations, None)
            for arm in RANKER_ARMS
            for seed in range(1, args.seeds + 1)
        ]
    todo = [] if args.report_only else [t for t in tasks if t[:3] + (t[3],) not in done]
    with ProcessPoolExecutor(args.workers) as pool, log.open("a") as fh:
        for record in pool.map(_task, todo):
            fh.write(json.dumps(record) + "\n")
            fh.flush()
            runs.append(record)
            print(
                f"{record['problem']:9} {record['method']:24} seed {record['seed']}: HV ratio "
                f"{record['hv']:.4f}, {record['wall']:.2f} s, {record['evaluations']} evaluations",
                flush=True,
            )
    return report(runs, args)


def _methods(args, key: str, runs: list[dict]) -> list[str]:
    """The methods run on problem ``key``: the pymoo peers, the presets and the judged preset.

    With ``--peers-from B`` the pymoo peers are NSGA-II and the best one at budget ``B`` in
    the run log (fewer runs for a larger budget).
    """
    peers = [f"pymoo:{a}" for a in args.pymoo]
    if args.peers_from is not None:
        earlier = {m: _summary(runs, key, m, args.peers_from) for m in peers}
        earlier = {m: s for m, s in earlier.items() if s}
        if not earlier:
            raise SystemExit(
                f"--peers-from {args.peers_from}: no pymoo run of {key} at that budget in the log"
            )
        best = max(earlier, key=lambda m: earlier[m]["hv"])
        peers = [m for m in peers if m in ("pymoo:nsga2", best)]
    methods = peers + list(args.presets)
    return methods + [m for m in [judged(args, key)] if m not in methods]


def judged(args, key: str) -> str:
    """The preset judged on problem ``key``: one per class (few, many, constrained)."""
    return {"many": args.preset_many, "constrained": args.preset_constrained}.get(
        SUITE[key].kind, args.preset
    )


def report(runs: list[dict], args) -> int:
    lines = [
        f"budget {args.evaluations} evaluations, {args.seeds} seeds; median HV ratio (min); "
        f"wall per evaluation relative to pymoo NSGA-II's"
        + (
            f"; pymoo peers: NSGA-II and the best at {args.peers_from} evaluations"
            if args.peers_from is not None
            else ""
        ),
        "",
        "| problem | best pymoo (which) | "
        + "".join(f"{p} | " for p in args.presets)
        + "judged preset | its HV ratio (min) | judged / best pymoo"
        + " | judged wall per eval / NSGA-II's | pass |",
        "|---" * (len(args.presets) + 7) + "|",
    ]
    all_ok = True
    for key in args.problems:
        summaries = {
            m: _summary(runs, key, m, args.evaluations)
            for m in [f"pymoo:{a}" for a in args.pymoo] + list(args.presets)
        }
        peers = {m: s for m, s in summaries.items() if m.startswith("pymoo:") and s}
        preset_name = judged(args, key)
        if preset_name not in summaries:
            summaries[preset_name] = _summary(runs, key, preset_name, args.evaluations)
        if not peers or summaries.get(preset_name) is None:
            continue
        best_name, best = max(peers.items(), key=lambda kv: kv[1]["hv"])
        mine = summaries[preset_name]
        nsga2 = summaries.get("pymoo:nsga2")
        paired = [
            r["wall_ratio"]
            for r in runs
            if r["problem"] == key
            and r["method"] == f"timing:{preset_name}"
            and r["budget"] == args.evaluations
        ]
        if paired:
            wall_ratio = median(paired)
        else:
            wall_ratio = mine["wall_per_eval"] / nsga2["wall_per_eval"] if nsga2 else float("nan")
        ok = mine["hv"] >= best["hv"] and wall_ratio <= 1.5
        all_ok &= ok
        cells = [
            f"{summaries[p]['hv']:.3f} ({summaries[p]['hv_min']:.3f})" if summaries[p] else "-"
            for p in args.presets
        ]
        capped = " capped" if best["evaluations"] < args.evaluations else ""
        lines.append(
            f"| {key} | {best['hv']:.4f} ({best_name[6:]}{capped}) | "
            + "".join(f"{c} | " for c in cells)
            + f"{preset_name} | {mine['hv']:.4f} ({mine['hv_min']:.3f})"
            + f" | {mine['hv'] / best['hv'] if best['hv'] > 0 else float('inf'):.3f} | "
            + f"{wall_ratio:.2f}x | {'yes' if ok else 'NO'} |"
        )
        _plot(args.out, key, summaries)
    lines += [
        "",
        "all methods (median HV ratio, median wall ms per 1000 evaluations, median evaluations):",
    ]
    for key in args.problems:
        parts = []
        listed = [f"pymoo:{a}" for a in args.pymoo] + list(args.presets)
        for m in listed + [m for m in [judged(args, key)] if m not in listed]:
            s = _summary(runs, key, m, args.evaluations)
            if s:
                parts.append(
                    f"{m} {s['hv']:.3f} / {1e6 * s['wall_per_eval']:.0f} ms / {s['evaluations']:.0f}"
                )
        lines.append(f"- {key}: " + "; ".join(parts))
    ranker_ok = True
    if args.rankers:
        general = _summary(runs, "dtlz2-3", "general", args.evaluations)
        lines += [
            "",
            "rankers on DTLZ2 (3 objectives), nsga2 with the ranker and diversity replaced:",
        ]
        for arm in RANKER_ARMS:
            s = _summary(runs, "dtlz2-3", f"ranker:{arm}", args.evaluations)
            if s and general:
                share = s["hv"] / general["hv"]
                if arm.endswith("clearing"):
                    ranker_ok &= share >= 0.8
                lines.append(
                    f"- {arm}: HV ratio {s['hv']:.3f} (min {s['hv_min']:.3f}), {share:.2f} of general's"
                )
    lines += [
        "",
        f"acceptance: {'PASS' if all_ok else 'FAIL'}"
        + (
            f"; rankers >= 0.8 of general: {'PASS' if ranker_ok else 'FAIL'}"
            if args.rankers
            else ""
        ),
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    tmp = args.out / ".table.md.tmp"
    tmp.write_text(text)
    os.replace(tmp, args.out / "table.md")
    return 0 if all_ok and ranker_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
