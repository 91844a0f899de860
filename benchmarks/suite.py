"""The standard suite of ``bench_engine``: problems, peer algorithms, hypervolume ratios, runs.

Each problem is a pymoo test problem (``pymoo.problems.get_problem``), run by the engine
through :class:`problems.benchmarks.pymoo_adapter.PymooProblem` and by pymoo's own algorithms
on the very same object, so every front is scored by the same objective code. The true front
is computed locally (:mod:`problems.benchmarks.fronts`); the reference point is its nadir plus
10 % of its range; a front's score is ``HV(feasible points) / HV(true front)``. Hypervolumes
are exact (moocore) up to 5 objectives and moocore's deterministic approximation
(``hv_approx``, 2^18 samples, about 0.1 % error at 8 objectives) above.

One run gives its final HV ratio, its wall time and an anytime curve (HV ratio after each
tenth of the budget). pymoo's algorithms run with their documented defaults: NSGA-II and
SMS-EMOA with 100 individuals, NSGA-III and MOEA/D with Das-Dennis reference directions
(12 divisions at 3 objectives, 6 at 5, 3 at 8; 99 divisions at 2), SMS-EMOA within
``sms_time_limit`` seconds (it computes exact hypervolume contributions, minutes a run above
3 objectives).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import moocore
import numpy as np

import evo
from evo.config import Termination, preset
from evo.history import hypervolume
from problems.benchmarks.fronts import reference_point, true_front, true_hypervolume
from problems.benchmarks.pymoo_adapter import PymooProblem, import_pymoo

__all__ = ["SuiteProblem", "SUITE", "PYMOO_ALGORITHMS", "Scorer", "run_engine", "run_pymoo"]


@dataclass(frozen=True)
class SuiteProblem:
    """One problem of the suite: its pymoo name and options, and its class."""

    key: str
    pymoo_name: str
    n_obj: int
    options: dict = field(default_factory=dict)
    kind: str = "few"  # "few" (2-3 objectives), "many" (5+), "constrained"

    def build(self, bits: int = 16) -> PymooProblem:
        problems = import_pymoo("pymoo.problems")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return PymooProblem(problems.get_problem(self.pymoo_name, **self.options), bits=bits)


def _dtlz(name: str, m: int, k: int, kind: str = "few", key: str | None = None) -> SuiteProblem:
    return SuiteProblem(key or f"{name}-{m}", name, m, {"n_var": m + k - 1, "n_obj": m}, kind)


SUITE: dict[str, SuiteProblem] = {
    p.key: p
    for p in [
        SuiteProblem("zdt1", "zdt1", 2),
        SuiteProblem("zdt2", "zdt2", 2),
        SuiteProblem("zdt3", "zdt3", 2),
        SuiteProblem("zdt4", "zdt4", 2),
        SuiteProblem("zdt6", "zdt6", 2),
        _dtlz("dtlz1", 3, 5),
        _dtlz("dtlz2", 3, 10),
        _dtlz("dtlz3", 3, 10),
        _dtlz("dtlz4", 3, 10),
        _dtlz("dtlz7", 3, 20),
        _dtlz("dtlz2", 5, 10, "many"),
        _dtlz("dtlz4", 5, 10, "many"),
        _dtlz("dtlz2", 8, 10, "many"),
        _dtlz("dtlz4", 8, 10, "many"),
        SuiteProblem("bnh", "bnh", 2, kind="constrained"),
        SuiteProblem("tnk", "tnk", 2, kind="constrained"),
        SuiteProblem("osy", "osy", 2, kind="constrained"),
        _dtlz("c1dtlz1", 3, 5, "constrained", "c1dtlz1"),
        _dtlz("c2dtlz2", 3, 10, "constrained", "c2dtlz2"),
        _dtlz("c3dtlz4", 3, 10, "constrained", "c3dtlz4"),
    ]
}

PYMOO_ALGORITHMS = ("nsga2", "sms-emoa", "nsga3", "moead")
_PARTITIONS = {2: 99, 3: 12, 5: 6, 8: 3}


class Scorer:
    """HV ratio of a front for one suite problem (true front, reference point, true HV)."""

    def __init__(self, spec: SuiteProblem) -> None:
        front = true_front(spec.pymoo_name, spec.n_obj)
        self.m = spec.n_obj
        self.reference = reference_point(front)
        self.true_hv = true_hypervolume(spec.pymoo_name, spec.n_obj, self.reference, front)

    def hypervolume(self, points: np.ndarray) -> float:
        f = np.asarray(points, dtype=np.float64).reshape(-1, self.m)
        f = f[np.all(f < self.reference, axis=1)]
        if len(f) == 0:
            return 0.0
        if self.m <= 5:
            return hypervolume(f, self.reference)
        return float(moocore.hv_approx(f, ref=self.reference, nsamples=1 << 18))

    def ratio(self, points: np.ndarray) -> float:
        return self.hypervolume(points) / self.true_hv


def _checkpoints(evaluations: int) -> list[int]:
    return [int(round(evaluations * k / 10)) for k in range(1, 11)]


def _snapshots_to_curve(snapshots, scorer: Scorer, evaluations: int) -> list[list[float]]:
    """``[[evaluations, HV ratio], ...]`` at each tenth of the budget from (n_eval, front) pairs."""
    curve, j = [], 0
    for mark in _checkpoints(evaluations):
        while j + 1 < len(snapshots) and snapshots[j + 1][0] <= mark:
            j += 1
        if snapshots and snapshots[j][0] <= mark:
            curve.append([mark, scorer.ratio(snapshots[j][1])])
    return curve


def run_engine(spec: SuiteProblem, config, evaluations: int, seed: int, scorer: Scorer):
    """One engine run (``config`` a GAConfig or a preset name): ``{"hv", "wall", ...}``."""
    problem = spec.build()
    snapshots: list[tuple[int, np.ndarray]] = []

    def record(report) -> None:
        snapshots.append((report.evaluations, report.front_objectives))

    config = preset(config) if isinstance(config, str) else config
    start = time.perf_counter()
    result = evo.run(
        problem=problem,
        config=config,
        # a generation adds at most population-size evaluations: stopping at the first
        # generation that reaches budget - population + 1 never exceeds the budget
        termination=Termination(max_evaluations=max(evaluations - config.population_size + 1, 1)),
        seed=seed,
        callbacks=[record],
    )
    wall = time.perf_counter() - start
    return {
        "hv": scorer.ratio(result.front_objectives),
        "wall": wall,
        "evaluations": int(result.evaluations),
        "curve": _snapshots_to_curve(snapshots, scorer, evaluations),
    }


def _pymoo_algorithm(name: str, m: int):
    util = import_pymoo("pymoo.util.ref_dirs")
    if name == "nsga2":
        return import_pymoo("pymoo.algorithms.moo.nsga2").NSGA2(pop_size=100)
    if name == "sms-emoa":
        return import_pymoo("pymoo.algorithms.moo.sms").SMSEMOA(pop_size=100)
    directions = util.get_reference_directions("das-dennis", m, n_partitions=_PARTITIONS[m])
    if name == "nsga3":
        return import_pymoo("pymoo.algorithms.moo.nsga3").NSGA3(ref_dirs=directions)
    if name == "moead":
        return import_pymoo("pymoo.algorithms.moo.moead").MOEAD(ref_dirs=directions)
    raise ValueError(f"unknown pymoo algorithm {name!r}; valid: {list(PYMOO_ALGORITHMS)}")


def _feasible_objectives(pop) -> np.ndarray:
    if pop is None:  # pymoo's result when no feasible solution was found
        return np.zeros((0, 1))
    f = pop.get("F")
    cv = pop.get("CV")
    if cv is None:
        return f
    return f[np.asarray(cv).reshape(-1) <= 0]


def run_pymoo(
    spec: SuiteProblem,
    name: str,
    evaluations: int,
    seed: int,
    scorer: Scorer,
    time_limit: float | None = None,
):
    """One pymoo run on the same problem object: ``{"hv", "wall", "evaluations", "curve"}``."""
    minimize = import_pymoo("pymoo.optimize").minimize
    termination_module = import_pymoo("pymoo.termination")
    problem = spec.build().problem
    snapshots: list[tuple[int, np.ndarray]] = []

    def record(algorithm) -> None:
        snapshots.append((algorithm.evaluator.n_eval, _feasible_objectives(algorithm.opt)))

    budget = termination_module.get_termination("n_eval", evaluations)
    if time_limit is not None:
        from pymoo.core.termination import TerminateIfAny

        clock = termination_module.get_termination(
            "time", time.strftime("%H:%M:%S", time.gmtime(time_limit))
        )
        budget = TerminateIfAny(budget, clock)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(
            problem,
            _pymoo_algorithm(name, spec.n_obj),
            budget,
            seed=seed,
            callback=record,
            verbose=False,
        )
    wall = time.perf_counter() - start
    return {
        "hv": scorer.ratio(_feasible_objectives(res.opt)),
        "wall": wall,
        "evaluations": int(res.algorithm.evaluator.n_eval),
        "curve": _snapshots_to_curve(snapshots, scorer, evaluations),
    }


def median(values) -> float:
    v = sorted(values)
    return (
        float(v[len(v) // 2])
        if len(v) % 2
        else float(np.mean(v[len(v) // 2 - 1 : len(v) // 2 + 1]))
    )


def wall_per_evaluation(run: dict) -> float:
    return run["wall"] / max(run["evaluations"], 1)
