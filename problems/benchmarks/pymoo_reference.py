"""pymoo's NSGA-II on the same benchmark problems: the reference optimiser of the comparisons.

pymoo searches real ``x`` in ``[0, 1]^n`` of its own twin of the problem (``zdt1``, ``zdt2``,
``zdt3``, ``dtlz2``), with ``NSGA2(pop_size=100)`` and pymoo's defaults (SBX eta 15, polynomial
mutation eta 20, duplicate elimination); its final solutions are re-evaluated with this
project's objective functions (``problem.objectives_of_x``), so both optimisers' fronts are
scored by the same code. pymoo is optional: :func:`pymoo_available` says whether it can be
imported. Used by ``benchmarks/bench_engine.py`` and ``experiments.ablation``.
"""

from __future__ import annotations

import importlib.util
import time
import warnings

import numpy as np

__all__ = ["PYMOO_TWINS", "pymoo_available", "run_pymoo_nsga2"]

#: Benchmarks of :mod:`problems.benchmarks` that have a pymoo twin (the deceptive trap has none).
PYMOO_TWINS = ("zdt1", "zdt2", "zdt3", "dtlz2")


def pymoo_available() -> bool:
    """Whether pymoo can be imported."""
    return importlib.util.find_spec("pymoo") is not None


def run_pymoo_nsga2(
    name: str, problem, evaluations: int, seed: int, pop_size: int = 100
) -> tuple[np.ndarray, float, int]:
    """pymoo NSGA-II on the twin of benchmark ``name`` within ``evaluations``.

    Args:
        name: one of :data:`PYMOO_TWINS`.
        problem: this project's instance of the benchmark (its number of variables and
            objectives are used, and its ``objectives_of_x`` re-evaluates pymoo's solutions).
        evaluations: pymoo's evaluation budget.
        seed: pymoo's seed.
        pop_size: NSGA-II's population size.

    Returns:
        ``(front objectives (n, M), wall seconds, generations)``.

    Raises:
        ValueError: ``name`` has no pymoo twin.
    """
    if name not in PYMOO_TWINS:
        raise ValueError(f"no pymoo twin for {name!r}; pymoo runs on {list(PYMOO_TWINS)}")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize
    from pymoo.problems import get_problem as pymoo_problem

    options = {"n_var": problem.layout.n_genes}
    if name == "dtlz2":
        options["n_obj"] = problem.n_objectives
    start = time.perf_counter()
    with warnings.catch_warnings():  # pymoo's compilation hint and deprecation notes
        warnings.simplefilter("ignore")
        res = minimize(
            pymoo_problem(name, **options),
            NSGA2(pop_size=pop_size),
            ("n_eval", int(evaluations)),
            seed=seed,
            verbose=False,
        )
    wall = time.perf_counter() - start
    x = np.atleast_2d(res.X)
    return problem.objectives_of_x(x), wall, int(res.algorithm.n_gen)
