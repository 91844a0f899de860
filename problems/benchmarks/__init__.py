"""Standard multi-objective test problems on Gray-coded genomes, for exercising the engine.

``ZDT1``, ``ZDT2``, ``ZDT3`` (:mod:`problems.benchmarks.zdt`), ``DTLZ2``
(:mod:`problems.benchmarks.dtlz`) and the GA-hard bi-objective ``DeceptiveTrap``
(:mod:`problems.benchmarks.deceptive`). Each implements :class:`evo.problem.Problem` and has a
``reference_point``, ``true_front(n)`` and ``hypervolume(front)`` (moocore). Build one by name
with :func:`get_problem`.

Any pymoo problem runs in the engine through :class:`problems.benchmarks.pymoo_adapter.PymooProblem`
(pymoo optional), and :mod:`problems.benchmarks.fronts` computes the true fronts of pymoo's
standard suite locally.
"""

from __future__ import annotations

from evo.registry import Registry
from problems.benchmarks.base import BenchmarkProblem
from problems.benchmarks.deceptive import DeceptiveTrap
from problems.benchmarks.dtlz import DTLZ2
from problems.benchmarks.zdt import ZDT1, ZDT2, ZDT3

__all__ = [
    "BenchmarkProblem",
    "ZDT1",
    "ZDT2",
    "ZDT3",
    "DTLZ2",
    "DeceptiveTrap",
    "PROBLEMS",
    "get_problem",
]

PROBLEMS: Registry[type[BenchmarkProblem]] = Registry("problem")
for _name, _cls in (
    ("zdt1", ZDT1),
    ("zdt2", ZDT2),
    ("zdt3", ZDT3),
    ("dtlz2", DTLZ2),
    ("deceptive-trap", DeceptiveTrap),
):
    PROBLEMS.register(_name, _cls)


def get_problem(name: str, **kwargs) -> BenchmarkProblem:
    """Build the benchmark problem registered as ``name`` with its keyword arguments.

    Raises:
        ValueError: if ``name`` is unknown (the message lists the valid names), or a keyword is
            not accepted by that problem.
    """
    return PROBLEMS.build(name, **kwargs)
