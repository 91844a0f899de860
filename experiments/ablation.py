"""``python -m experiments.ablation``: ranker x diversity x problem x seeds, with corrected tests.

Every *arm* is the ``nemes2016`` GA preset with its ranker (block, slice, quantity,
weighted-sum) and its diversity measure (``off``, or a name of :mod:`evo.diversity`: by
default ``crowding``, the secondary key within a rank) changed; the baseline arm is the preset
itself (``quantity``, ``off``). Each arm runs on each problem for each seed. Where pymoo is
installed, benchmarks with a pymoo twin also get a reference arm, pymoo's NSGA-II
(:mod:`problems.benchmarks.pymoo_reference`), with the median evaluation count of the GA arms
on that problem as its budget.

Metrics (lower is better except hypervolume):

* quadrotor (an identification case, :class:`experiments._problems.QuadrotorSpec`, scored by
  the held-out error): the model ``identify``'s default delivers (the GA from the class
  search's point, then the nested final choice of :mod:`problems.quadrotor.smooth_ga`,
  refitted on all the training data), judged by its relative RMS torque error on the case's
  test window and its D(q) error (worst entry's max ``|D - J|`` over the training support, as
  a fraction of max ``|J|``); the held-out score, the evaluations and wall time;
* benchmarks: the hypervolume of the final front, the hypervolume gap (score), the
  evaluations to reach half the true front's hypervolume (``inf`` when never), wall time.

Tables give median [IQR] per arm and the two-sided Mann-Whitney U p-value against the
baseline arm, Holm-adjusted within each (problem, metric) family
(:mod:`experiments._significance`); ``*`` marks adjusted p < 0.05.

Writes to ``--out`` (default ``results/ablation``): ``ablation.md``, ``ablation.csv`` (the
long table: one row per problem, arm and metric), ``ablation.parquet`` (one row per run),
``convergence.parquet`` (score per generation and GA run) and ``convergence_<problem>.png``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evo.backends.cli import add_backend_arguments, task_parallelism_from_args
from experiments._cli import ArgumentParser, UserError, positive_int, run_main
from experiments._parallel import map_tasks
from experiments._problems import (
    DEFAULT_CASE,
    PROBLEM_NAMES,
    ProblemSpec,
    problem_spec,
    spec_class,
)
from experiments._results import atomic_write_figure, atomic_write_parquet, atomic_write_text
from experiments._significance import holm, mann_whitney_p

__all__ = [
    "BASELINE",
    "DIVERSITY_NAMES",
    "RANKER_NAMES",
    "REFERENCE",
    "run_cell",
    "run_reference_cell",
    "summarise",
    "main",
]

DEFAULT_OUT = Path("results") / "ablation"
RANKER_NAMES = ("block", "slice", "quantity", "weighted-sum")
DIVERSITY_NAMES = ("off", "crowding", "reference-directions", "hv-contribution", "clearing")
#: The baseline arm: the nemes2016 preset unchanged.
BASELINE = ("quantity", "off")
#: The reference arm's name (pymoo NSGA-II): ranker column "pymoo-nsga2", diversity "-".
REFERENCE = ("pymoo-nsga2", "-")
DEFAULT_PROBLEMS = ("quadrotor", "zdt1", "zdt2", "zdt3", "dtlz2", "deceptive-trap")

#: Metrics per kind of problem, in table order; the first is the headline.
QUADROTOR_METRICS = ("test_relative_rms", "inertia_error", "score", "evaluations", "wall_seconds")
BENCHMARK_METRICS = ("hypervolume", "score", "evaluations_to_target", "wall_seconds")
HIGHER_IS_BETTER = ("hypervolume",)


def _metrics(spec: ProblemSpec) -> tuple[str, ...]:
    return QUADROTOR_METRICS if spec.has_test_window else BENCHMARK_METRICS


def _arm(ranker: str, diversity: str) -> str:
    return f"{ranker}/{diversity}"


def run_cell(
    spec: ProblemSpec | str,
    ranker: str,
    diversity: str,
    seed: int,
    generations: int,
    refine: bool = False,
) -> dict:
    """One GA run of the arm (``ranker``, ``diversity``) on ``spec``: its metrics and trace.

    Args:
        spec: the problem (a spec, or a ``--problem`` name with default options).
        ranker: a name in :data:`RANKER_NAMES`.
        diversity: ``"off"`` or a name of :mod:`evo.diversity`.
        seed: the GA seed.
        generations: generations of the run.
        refine: the quadrotor's variable-projection refinement (off: about 5x cheaper).
    """
    import evo
    from evo.config import Termination, preset

    spec = problem_spec(spec) if isinstance(spec, str) else spec
    smooth_ga = None
    if spec.tunes_method:  # identify's default: the smooth-class GA and its nested choice
        from experiments._sweep_method import default_method_params, smooth_ga_for

        train, _ = spec.datasets()
        source = spec.case_name or str(spec.options.get("data_path"))
        smooth_ga = smooth_ga_for(train, default_method_params(), {"refine": refine}, source)
        problem = smooth_ga.problem
    else:
        problem = spec.build({"refine": refine} if spec.tunes_refinement else None)
    config = preset("nemes2016").replace(
        ranker=ranker, diversity=None if diversity == "off" else diversity
    )
    trace: list[tuple[int, int, float]] = []

    def record(report):
        trace.append(
            (
                int(report.generation),
                int(report.evaluations),
                spec.score(problem, report.front_objectives),
            )
        )

    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=config,
        termination=Termination(generations=generations),
        seed=seed,
        callbacks=[record],
        initial_genes=None if smooth_ga is None else smooth_ga.initial_genes,
    )
    wall = time.perf_counter() - start
    front = np.asarray(result.front_objectives)
    row = _row(spec, problem, ranker, diversity, seed, front, wall)
    row.update(
        generations=int(result.generations),
        evaluations=int(result.evaluations),
        population_digest=result.population_digest(),
        trace=trace,
    )
    reached = [e for _, e, s in trace if s <= spec.target]
    row["evaluations_to_target"] = (
        math.nan if math.isnan(spec.target) else float(reached[0]) if reached else math.inf
    )
    if spec.has_test_window and smooth_ga is not None:
        row["test_relative_rms"], row["inertia_error"] = _judged(spec, smooth_ga, result)
    return row


def _judged(spec: ProblemSpec, smooth_ga, result) -> tuple[float, float]:
    """Test-window and D(q) errors of the model ``identify`` delivers from ``result``: the
    nested final choice, refitted on the whole training set."""
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
    from problems.quadrotor.cases import get_case
    from problems.quadrotor.final_model import NoUsableModel

    train, test = spec.datasets()
    try:
        model = smooth_ga.final_model(result.front_genes, result.front_objectives).model
    except NoUsableModel:
        return math.inf, math.inf
    inertia = inertia_errors(model, get_case(spec.case_name).params, inertia_grid(train))
    return torque_errors(model, test).relative_rms, inertia.worst_scaled


def _row(spec, problem, ranker, diversity, seed, front, wall) -> dict:
    ref = getattr(problem, "reference_point", None)
    return {
        "problem": spec.name,
        "ranker": ranker,
        "diversity": diversity,
        "arm": _arm(ranker, diversity),
        "seed": seed,
        "score": spec.score(problem, front),
        "hypervolume": float(problem.hypervolume(front)) if ref is not None else math.nan,
        "test_relative_rms": math.nan,
        "inertia_error": math.nan,
        "evaluations_to_target": math.nan,
        "wall_seconds": wall,
    }


def run_reference_cell(spec: ProblemSpec | str, seed: int, evaluations: int) -> dict:
    """One pymoo NSGA-II run (the reference arm) on a benchmark with a pymoo twin."""
    from problems.benchmarks.pymoo_reference import run_pymoo_nsga2

    spec = problem_spec(spec) if isinstance(spec, str) else spec
    problem = spec.build()
    front, wall, n_gen = run_pymoo_nsga2(spec.name, problem, evaluations, seed)
    row = _row(spec, problem, *REFERENCE, seed, front, wall)
    row.update(generations=n_gen, evaluations=int(evaluations), population_digest="", trace=[])
    return row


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


def summarise(runs, arms: Sequence[str] | None = None):
    """The long table: one row per (problem, metric, arm) with ``n``, ``median``, ``q1``,
    ``q3``, ``cell`` (median [IQR] text), ``p`` (two-sided Mann-Whitney U against the
    baseline arm), ``p_holm`` (Holm-adjusted within the (problem, metric) family) and
    ``significant`` (``p_holm < 0.05``)."""
    import pandas as pd

    baseline = _arm(*BASELINE)
    rows = []
    for problem in dict.fromkeys(runs["problem"]):
        sub = runs[runs["problem"] == problem]
        order = [a for a in (arms or dict.fromkeys(sub["arm"])) if a in set(sub["arm"])]
        for metric in [m for m in _metrics(problem_spec(problem)) if m in sub]:
            values = {a: sub.loc[sub["arm"] == a, metric].to_numpy(float) for a in order}
            if all(np.all(np.isnan(v)) for v in values.values()):
                continue
            family = []
            for a in order:
                v = values[a][~np.isnan(values[a])]
                first = sub.loc[sub["arm"] == a].iloc[0]
                row = {
                    "problem": problem,
                    "metric": metric,
                    "arm": a,
                    "ranker": first["ranker"],
                    "diversity": first["diversity"],
                    "n": int(v.size),
                    "median": math.nan,
                    "q1": math.nan,
                    "q3": math.nan,
                    "cell": "n/a",
                    "p": math.nan,
                }
                if v.size:
                    q1, med, q3 = _percentiles(v, [25, 50, 75])
                    row.update(
                        median=med, q1=q1, q3=q3, cell=f"{_fmt(med)} [{_fmt(q1)}, {_fmt(q3)}]"
                    )
                if a != baseline and baseline in values:
                    row["p"] = mann_whitney_p(values[a], values[baseline])
                family.append(row)
            adjusted = holm([r["p"] for r in family])
            for r, p in zip(family, adjusted, strict=True):
                r["p_holm"] = float(p)
                r["significant"] = bool(p < 0.05) if not math.isnan(p) else False
            rows += family
    return pd.DataFrame(rows)


def _metric_title(metric: str) -> str:
    return {
        "test_relative_rms": "test-window error",
        "inertia_error": "D(q) error",
        "score": "score",
        "evaluations": "evaluations",
        "hypervolume": "hypervolume",
        "evaluations_to_target": "evals to target",
        "wall_seconds": "wall s",
    }[metric]


def markdown(table, runs, command: str) -> str:
    """One table per problem: a row per arm, median [IQR] and Holm-adjusted p per metric."""
    baseline = _arm(*BASELINE)
    lines = [
        "# Ranker x diversity ablation",
        "",
        f"Command: `{command}`",
        "",
        "Arms: the nemes2016 preset with the ranker and the diversity measure (secondary key "
        f"within a rank) changed; baseline `{baseline}` (the preset itself); `pymoo-nsga2/-`: "
        "pymoo's NSGA-II at the GA arms' median evaluation count (benchmarks with a pymoo "
        "twin, where pymoo is installed). Cells: median [IQR] over seeds; p: two-sided "
        f"Mann-Whitney U against `{baseline}`, Holm-adjusted within each problem and metric; "
        "`*`: adjusted p < 0.05. Lower is better except hypervolume. Quadrotor: "
        "test-window error = relative RMS torque error of the identified model on the case's "
        "test window (never used by the GA); D(q) error = worst entry's max |D - J| over the "
        "training support / max |J|; score = log10 held-out MSE. Benchmarks: score = "
        "hypervolume gap; evals to target: evaluations until the gap reached 0.5 (inf: never).",
        "",
    ]
    for problem in dict.fromkeys(table["problem"]):
        sub = table[table["problem"] == problem]
        metrics = list(dict.fromkeys(sub["metric"]))
        seeds = int(runs.loc[runs["problem"] == problem, "seed"].nunique())
        gens = runs.loc[(runs["problem"] == problem) & (runs["ranker"] != REFERENCE[0])]
        lines.append(
            f"## {problem} ({seeds} seeds, {int(gens['generations'].median())} generations)"
        )
        lines.append("")
        header = ["ranker", "diversity"]
        for m in metrics:
            header += [_metric_title(m), "p"]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for arm in dict.fromkeys(sub["arm"]):
            rows = sub[sub["arm"] == arm].set_index("metric")
            first = rows.iloc[0]
            cells = [first["ranker"], first["diversity"]]
            for m in metrics:
                r = rows.loc[m]
                cells.append(r["cell"])
                p = r["p_holm"]
                cells.append("" if p != p else f"{p:.2g}{'*' if r['significant'] else ''}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _plots(conv, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for problem in dict.fromkeys(conv["problem"]):
        fig, ax = plt.subplots(figsize=(6, 4))
        sub_problem = conv[conv["problem"] == problem]
        for arm in dict.fromkeys(sub_problem["arm"]):
            sub = sub_problem[sub_problem["arm"] == arm]
            g = sub.groupby("generation")
            evals = g["evaluations"].median()
            q = g["score"].quantile([0.25, 0.5, 0.75]).unstack()
            q = q.replace([np.inf, -np.inf], np.nan)
            ax.plot(evals.to_numpy(), q[0.5].to_numpy(), label=arm)
            ax.fill_between(evals.to_numpy(), q[0.25].to_numpy(), q[0.75].to_numpy(), alpha=0.2)
        ax.set_xlabel("evaluations (median over seeds)")
        ax.set_ylabel(problem_spec(problem).score_name)
        ax.set_title(f"{problem}: median and IQR over seeds")
        ax.legend(fontsize="small")
        fig.tight_layout()
        path = atomic_write_figure(fig, out / f"convergence_{problem}.png")
        plt.close(fig)
        paths.append(path)
    return paths


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m experiments.ablation",
        description="Ranker x diversity ablation: arms of the nemes2016 preset x problems x "
        "seeds, with Holm-corrected Mann-Whitney tests against the preset itself.",
    )
    p.add_argument("--seeds", type=positive_int, default=10, help="seeds per cell (0..N-1)")
    p.add_argument(
        "--generations",
        type=positive_int,
        default=None,
        help="generations per run (default: 15 for the quadrotor case, 50 for quadrotor-paper, "
        "200 for the benchmarks)",
    )
    p.add_argument(
        "--problems",
        nargs="+",
        default=list(DEFAULT_PROBLEMS),
        metavar="PROBLEM",
        help=f"problems, from {list(PROBLEM_NAMES)}",
    )
    p.add_argument(
        "--case",
        default=DEFAULT_CASE,
        help="identification case of the quadrotor problem",
    )
    p.add_argument(
        "--rankers",
        nargs="+",
        default=list(RANKER_NAMES),
        metavar="RANKER",
        help=f"rankers, from {list(RANKER_NAMES)}",
    )
    p.add_argument(
        "--diversity",
        nargs="+",
        default=["off", "crowding"],
        metavar="DIVERSITY",
        help=f"diversity settings, from {list(DIVERSITY_NAMES)}",
    )
    p.add_argument(
        "--refine",
        action="store_true",
        help="quadrotor: run the variable-projection refinement in every evaluation (about "
        "5x dearer)",
    )
    p.add_argument(
        "--no-reference",
        action="store_true",
        help="no pymoo NSGA-II reference arm",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    add_backend_arguments(p, level="task")
    return p


def _command(args) -> str:
    parts = ["python -m experiments.ablation", f"--seeds {args.seeds}"]
    if args.generations is not None:
        parts.append(f"--generations {args.generations}")
    parts.append("--problems " + " ".join(args.problems))
    if args.case != DEFAULT_CASE:
        parts.append(f"--case {args.case}")
    parts.append("--rankers " + " ".join(args.rankers))
    parts.append("--diversity " + " ".join(args.diversity))
    if args.refine:
        parts.append("--refine")
    if args.no_reference:
        parts.append("--no-reference")
    return " ".join(parts)


def _check_names(flag: str, names: Sequence[str], valid: Sequence[str]) -> list[str]:
    for name in names:
        if name not in valid:
            raise UserError(f"{flag}: unknown name {name!r}; valid: {list(valid)}")
    return list(dict.fromkeys(names))


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from problems.benchmarks.pymoo_reference import PYMOO_TWINS, pymoo_available

    args = build_parser().parse_args(argv)
    try:
        tasks = task_parallelism_from_args(args)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    problems = _check_names("--problems", args.problems, PROBLEM_NAMES)
    rankers = _check_names("--rankers", args.rankers, RANKER_NAMES)
    diversities = _check_names("--diversity", args.diversity, DIVERSITY_NAMES)
    try:
        specs = {
            name: problem_spec(
                name, **({"case": args.case} if "case" in (spec_class(name).accepts or ()) else {})
            )
            for name in problems
        }
    except ValueError as exc:
        raise UserError(f"--case: {exc}") from None
    arms = [(r, d) for r in rankers for d in diversities]
    if BASELINE not in arms:
        arms.insert(0, BASELINE)
    cells = [
        (
            specs[name],
            ranker,
            diversity,
            seed,
            args.generations or specs[name].ablation_generations,
            args.refine,
        )
        for name in problems
        for ranker, diversity in arms
        for seed in range(args.seeds)
    ]
    reference = [
        name
        for name in problems
        if name in PYMOO_TWINS and not args.no_reference and pymoo_available()
    ]
    print(
        f"ablation: {len(cells)} GA runs ({len(problems)} problems x {len(arms)} arms x "
        f"{args.seeds} seeds)"
        + (f" and {len(reference) * args.seeds} pymoo NSGA-II runs" if reference else "")
        + f" on {tasks.workers} {tasks.backend} worker(s)",
        flush=True,
    )
    start = time.perf_counter()
    results = _map_cells(run_cell, cells, tasks)
    if reference:
        budgets = {
            name: int(np.median([r["evaluations"] for r in results if r["problem"] == name]))
            for name in reference
        }
        calls = [(specs[n], seed, budgets[n]) for n in reference for seed in range(args.seeds)]
        results += _map_cells(run_reference_cell, calls, tasks)
    runs = pd.DataFrame([{k: v for k, v in r.items() if k != "trace"} for r in results])
    conv = pd.DataFrame(
        [
            {
                "problem": r["problem"],
                "arm": r["arm"],
                "seed": r["seed"],
                "generation": g,
                "evaluations": e,
                "score": s,
            }
            for r in results
            for g, e, s in r["trace"]
        ]
    )
    arm_order = [_arm(*a) for a in arms] + [_arm(*REFERENCE)]
    table = summarise(runs, arm_order)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_parquet(runs, out / "ablation.parquet")
    atomic_write_parquet(conv, out / "convergence.parquet")
    atomic_write_text(table.to_csv(index=False), out / "ablation.csv")
    md = markdown(table, runs, _command(args))
    atomic_write_text(md, out / "ablation.md")
    _plots(conv, out)
    print(md)
    print(f"{len(results)} runs in {time.perf_counter() - start:.1f} s; outputs in {out}/")
    return 0


def _map_cells(fn, cells, tasks) -> list[dict]:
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
            f"[{finished}/{len(cells)}] {r['problem']} {r['arm']} seed {r['seed']}: "
            f"score {r['score']:.4g} ({r['wall_seconds']:.1f} s; "
            f"{elapsed:.0f} s elapsed, ~{left:.0f} s left)",
            flush=True,
        )

    return map_tasks(fn, cells, tasks.backend, tasks.workers, tasks.address, on_result=progress)


if __name__ == "__main__":
    run_main(main)
