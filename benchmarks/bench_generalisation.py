"""Do identified models generalise? Test-window errors of each method on every case (issue 9).

For every identification case of :mod:`problems.quadrotor.cases` (or ``--cases``), every
registered method (:data:`METHODS`) fits a model on the case's training data; the model is then
judged on independent truth (:mod:`problems.quadrotor.assessment`):

* the relative RMS torque error on the training data and on the (noise-free) test data;
* the worst entry's largest |D_ij(q) - J_ij(q)| over the training data's (phi, theta) support,
  as a percentage of max |J| (the scale of the matrix);
* the smallest eigenvalue of D(q) on that support (``NOT PD`` when it is <= 0), beside the
  truth's;
* the wall time of the fit;

flight-log cases (``*-angles``) are first turned into data sets with the derivative estimation
chosen from the noisy angles (``--derivatives auto`` of ``experiments.identify``), shown in the
``derivatives`` column (``exact`` for the other cases);

and the ratio of each method's test error to that of each baseline of :data:`BASELINES`
(``uniform+LS``, ``bspline-ls``, the rigid-body white-box ``rigid-body``, ``paper``,
``generalising``) that it follows; ``greybox`` rows also show the share of the training torque
its fuzzy correction carries. With
several ``--seeds`` the table shows the median over seeds; ``--csv`` writes one row per (case,
method, seed).

A method is one function ``(train_df, case, generations, seed) -> FuzzyInertiaModel`` in
:data:`METHODS`; every registered method gets a column group and ratio columns.

Run: ``python -m benchmarks.bench_generalisation [--cases unequal-sines paper-flat]
[--generations 10] [--seeds 0 1] [--methods generalising structure]
[--csv results/generalisation.csv]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

import evo
from evo.atomic import atomic_write
from evo.config import Termination, preset
from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
from problems.quadrotor.cases import CASES, IdentificationCase, get_case
from problems.quadrotor.class_search import search_model_class
from problems.quadrotor.derivative_choice import prepare_log
from problems.quadrotor.final_model import fit_model
from problems.quadrotor.fuzzy import FULL_ENTRIES, FuzzyInertiaModel, uniform_genes
from problems.quadrotor.greybox import fit_greybox
from problems.quadrotor.greybox_ga import GreyBoxGA
from problems.quadrotor.physics import DerivativeSettings, dataset_arrays
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.rigid_body import fit_rigid_body
from problems.quadrotor.scoring import StructureSearch
from problems.quadrotor.smooth_ga import SmoothGA
from problems.quadrotor.solve import TrainingData

#: Flight-log cases are decimated after differentiation to at most this many samples.
LOG_MAX_SAMPLES = 500

Method = Callable[[pd.DataFrame, IdentificationCase, int, int], FuzzyInertiaModel]


def uniform_least_squares(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Uniform partitions, plain least squares (minimum norm), no GA and no refinement."""
    problem = QuadrotorProblem.from_dataset(train, source=case.name, refine=False)
    genes = uniform_genes(problem.data.n_partitions, problem.memberships)
    return problem.model_of(genes)[0]


def bspline_least_squares(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Issue 24's untuned smooth baseline: every entry of D a function of (phi, theta) in a
    tensor-product uniform cubic B-spline partition with 4 memberships per input (no interior
    knot), constant consequents (96 in all), plain least squares; no GA, no regularisation."""
    data = TrainingData.from_dataset(
        train, source=case.name, memberships=2, entries=FULL_ENTRIES, family="bspline4",
        consequent_order=0,
    )  # fmt: skip
    return fit_model(uniform_genes(data.n_partitions, data.memberships), data, refine=False)


def smooth_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Cubic B-spline memberships with local linear consequents, uniform knots; the knot count
    and each entry's inputs chosen by the cross-validation error of the smoothness-regularised
    fit (:func:`problems.quadrotor.class_search.search_model_class`). No GA: deterministic."""
    return search_model_class(train, source=case.name).model


def rigid_body_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Issue 29's white-box: least squares on the six entries of a constant body tensor,
    constrained to a physically valid one (:func:`problems.quadrotor.rigid_body.fit_rigid_body`)."""
    return fit_rigid_body(train, provenance={"data_source": case.name}).model


def greybox_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Issue 29's grey-box (:func:`problems.quadrotor.greybox.fit_greybox`): the rigid body
    plus a fuzzy correction regularised toward zero, class and strength by cross-validation;
    the correction's share of the training torque is kept in the provenance."""
    fit = fit_greybox(train, source=case.name)
    fit.model.provenance["correction_share"] = fit.correction_share
    return fit.model


def paper_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Nemes (2016): GA with refinement on the whole training set, lowest training MSE."""
    problem = QuadrotorProblem.from_dataset(train, source=case.name)
    return _final_model_of_run(problem, generations, seed)


def generalising_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """The default of ``experiments.identify``: the same GA, chromosomes scored by the
    selection-part error of a smoothness-regularised fit on the rest of the training data,
    the front's best on the selection part refitted on all the training data."""
    problem = QuadrotorProblem.generalising(train, source=case.name)
    return _final_model_of_run(problem, generations, seed)


def _final_model_of_run(
    problem: QuadrotorProblem, generations: int, seed: int
) -> FuzzyInertiaModel:
    """The GA on ``problem``; its final model (the front's lowest first objective: held-out
    or training error, refitted on all the data)."""
    result = evo.run(
        problem=problem,
        config=preset("nemes2016"),
        termination=Termination(generations=generations),
        seed=seed,
    )
    return problem.final_model(result.front_genes, result.front_objectives).model


def smooth_ga_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Issue 24's GA on the smooth class (:class:`~problems.quadrotor.smooth_ga.SmoothGA`):
    the class search and the GA over knot counts and positions on the inner part of the
    training set, the class search's point in the initial population, the final choice by
    the outer part's error, refitted on all the training data."""
    return _nested_run(SmoothGA.build(train, source=case.name), generations, seed)


def greybox_ga_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """Issue 28's GA on the grey-box's correction (:class:`~problems.quadrotor.greybox_ga.
    GreyBoxGA`): knot counts and positions of the correction searched by blocked CV on the
    inner part, the deterministic grey-box's classes in the initial population, the final
    choice by the outer part's error; the correction's share is kept in the provenance."""
    model = _nested_run(GreyBoxGA.build(train, source=case.name), generations, seed)
    _, q, dq, ddq, _ = dataset_arrays(train)
    share = np.linalg.norm(model.correction_torque(q, dq, ddq)) / max(
        np.linalg.norm(model.torque(q, dq, ddq)), 1e-300
    )
    model.provenance["correction_share"] = float(share)
    return model


def _nested_run(nested_ga, generations: int, seed: int) -> FuzzyInertiaModel:
    """The GA of a nested-choice method from its reference's points; its final model."""
    result = evo.run(
        problem=nested_ga.problem,
        config=preset("nemes2016"),
        termination=Termination(generations=generations),
        seed=seed,
        initial_genes=nested_ga.initial_genes,
    )
    return nested_ga.final_model(result.front_genes, result.front_objectives).model


def structure_method(
    train: pd.DataFrame, case: IdentificationCase, generations: int, seed: int
) -> FuzzyInertiaModel:
    """The generalising method with structure optimisation (``--structure 2-7``): the GA also
    chooses the memberships of each partition; the same population and generations (the same
    evaluation budget) as the fixed five-membership runs."""
    problem = QuadrotorProblem.generalising(
        train, source=case.name, structure=StructureSearch(2, 7)
    )
    return _final_model_of_run(problem, generations, seed)


#: The compared methods, in table order; the :data:`BASELINES` are those of the ratio columns.
METHODS: dict[str, Method] = {
    "uniform+LS": uniform_least_squares,
    "bspline-ls": bspline_least_squares,
    "rigid-body": rigid_body_method,
    "greybox": greybox_method,
    "smooth": smooth_method,
    "smooth-ga": smooth_ga_method,
    "greybox-ga": greybox_ga_method,
    "paper": paper_method,
    "generalising": generalising_method,
    "structure": structure_method,
}
BASELINES = ("uniform+LS", "bspline-ls", "rigid-body", "paper", "generalising")


def assess(
    case: IdentificationCase, methods: dict[str, Method], generations: int, seeds: list[int]
) -> list[dict]:
    """One row per (method, seed) with the case's test and inertia errors and the wall time."""
    train, test = case.datasets()
    derivatives = "exact"
    if case.log_form:  # a flight log: derivatives chosen from the noisy angles, as identify does
        train, choice, _ = prepare_log(
            case.training_log(), DerivativeSettings("auto"), max_samples=LOG_MAX_SAMPLES
        )
        derivatives = choice.settings.spec()
    grid = inertia_grid(train)
    rows = []
    for name, method in methods.items():
        for seed in seeds:
            start = time.perf_counter()
            model = method(train, case, generations, seed)
            wall = time.perf_counter() - start
            inertia = inertia_errors(model, case.params, grid)
            test_errors = torque_errors(model, test)
            rows.append(
                {
                    "case": case.name,
                    "method": name,
                    "seed": seed,
                    "n_train": len(train),
                    "n_test": len(test),
                    "derivatives": derivatives,
                    "train_relative_rms": torque_errors(model, train).relative_rms,
                    "test_relative_rms": test_errors.relative_rms,
                    "test_mse": test_errors.mse,
                    "test_max_abs": test_errors.max_abs,
                    "worst_entry": inertia.worst_entry,
                    "worst_scaled": inertia.worst_scaled,
                    "min_eigenvalue": inertia.min_eigenvalue,
                    "truth_min_eigenvalue": inertia.truth_min_eigenvalue,
                    "positive_definite": inertia.positive_definite,
                    "grid_points": inertia.n_points,
                    "wall_seconds": wall,
                    "correction_share": model.provenance.get("correction_share", float("nan")),
                }
            )
    return rows


def ratio_pairs(methods: list[str]) -> list[tuple[str, str]]:
    """(method, baseline) pairs of the ratio columns: every method against each baseline that
    precedes it (``paper / uniform+LS``; a new method against both baselines)."""
    pairs = []
    for b in BASELINES:
        if b not in methods:
            continue
        earlier = BASELINES[: BASELINES.index(b) + 1]
        pairs += [(m, b) for m in methods if m not in earlier]
    return pairs


def _percent(x: float) -> str:
    return f"{100 * x:.3g}"


def markdown_table(rows: pd.DataFrame, methods: list[str]) -> str:
    """Median over seeds, one line per case, one column group per method, then the ratios."""
    numeric = [
        "train_relative_rms",
        "test_relative_rms",
        "worst_scaled",
        "min_eigenvalue",
        "wall_seconds",
        "correction_share",
    ]
    med = rows.groupby(["case", "method"], sort=False)[numeric].median()
    header = ["case", "N train/test", "derivatives", "min eig J"]
    for m in methods:
        header += [f"{m} train %", f"{m} test %", f"{m} D err %", f"{m} min eig", f"{m} s"]
        if m == "greybox":
            header.append("greybox correction share %")
    ratios = ratio_pairs(methods)
    header += [f"{m} / {b}" for m, b in ratios]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for case, group in rows.groupby("case", sort=False):
        first = group.iloc[0]
        cells = [
            case,
            f"{first.n_train}/{first.n_test}",
            first.derivatives,
            f"{first.truth_min_eigenvalue:.3g}",
        ]
        for m in methods:
            r = med.loc[(case, m)]
            worst = group[group.method == m].worst_entry.mode().iloc[0]
            eig = f"{r.min_eigenvalue:.3g}" + ("" if r.min_eigenvalue > 0 else " NOT PD")
            cells += [
                _percent(r.train_relative_rms),
                _percent(r.test_relative_rms),
                f"{_percent(r.worst_scaled)} ({worst})",
                eig,
                f"{r.wall_seconds:.3g}",
            ]
            if m == "greybox":
                cells.append(_percent(r.correction_share))
        for m, b in ratios:
            cells.append(
                f"{med.loc[(case, m)].test_relative_rms / med.loc[(case, b)].test_relative_rms:.3g}"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), help="case names (default: all)")
    ap.add_argument("--generations", type=int, default=10, help="GA generations per run")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="GA seeds")
    ap.add_argument(
        "--methods",
        nargs="+",
        default=list(METHODS),
        choices=list(METHODS),
        help="methods to compare (default: all)",
    )
    ap.add_argument("--csv", type=Path, default=None, help="write every row to this CSV file")
    args = ap.parse_args(argv)
    try:
        cases = [get_case(name) for name in args.cases]
    except ValueError as exc:
        ap.error(f"--cases: {exc}")
    if args.generations < 0:
        ap.error(f"--generations must be >= 0; got {args.generations}")
    methods = {m: METHODS[m] for m in METHODS if m in args.methods}
    rows: list[dict] = []
    with threadpool_limits(1):
        for case in cases:
            start = time.perf_counter()
            rows += assess(case, methods, args.generations, args.seeds)
            print(f"{case.name}: {time.perf_counter() - start:.1f} s", flush=True)
    table = pd.DataFrame(rows)
    print(
        f"\n{args.generations} generations, seeds {args.seeds}, 1 BLAS thread; errors in % "
        "(relative RMS torque error; D err = worst entry's max |D - J| / max |J| on the training "
        "data's (phi, theta) support); ratios are test errors\n"
    )
    print(markdown_table(table, list(methods)))
    if args.csv is not None:
        atomic_write(args.csv, lambda fh: table.to_csv(fh, index=False))
        print(f"\nrows written to {args.csv}")


if __name__ == "__main__":
    main()
