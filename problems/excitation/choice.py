"""The design chosen from a GA run's front: the feasible member best on one objective, or on
both expected prediction errors at once (``prediction``, the default identification's, and
``uniform-ls``, uniform + least squares'), with no weight to choose:

``"product"``
    the lowest product of the two errors (sum of their ``log10``);
``"baselines"``
    the lowest of the larger of the two ratios to the best flyable baseline's error
    (:func:`~problems.excitation.baselines.flyable_baselines`, scored by the same criteria on
    the same representative flights): the member whose worse method gains most over the best
    baseline, the question the benchmark asks (issue 27), at design time.

The run itself belongs to its caller (``experiments.design_excitation``, the excitation
benchmark): a problem package describes and scores designs, it never drives the engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from problems.excitation.assessment import ExcitationAssessment
from problems.excitation.baselines import flyable_baselines
from problems.excitation.design import SineExcitation
from problems.excitation.problem import ExcitationProblem

__all__ = ["PRODUCT", "BASELINES", "Design", "NoFeasibleDesign", "best_baseline", "choose_design"]

#: The ``select`` values over both prediction objectives (module docstring), and those objectives.
PRODUCT = "product"
BASELINES = "baselines"
PRODUCT_OF = ("prediction", "uniform-ls")


class NoFeasibleDesign(ValueError):
    """The run ended without any feasible excitation."""


@dataclass(frozen=True)
class Design:
    """The chosen excitation with its assessment.

    Attributes:
        excitation: the design.
        assessment: its criteria, extremes and violations.
        genes: ``(n_genes,)`` its genes.
    """

    excitation: SineExcitation
    assessment: ExcitationAssessment
    genes: np.ndarray


def choose_design(problem: ExcitationProblem, result: Any, select: str = "d-optimal") -> Design:
    """The front member of ``result`` (an :class:`evo.RunResult` of ``problem``) that
    minimises objective ``select``, with its assessment.

    Args:
        problem: the design problem the run evolved.
        result: the run; its ``front_genes`` / ``front_objectives`` hold only feasible designs.
        select: one of ``problem.objectives`` (``"condition"``, ``"d-optimal"``,
            ``"prediction"``, ``"uniform-ls"``), or :data:`PRODUCT` or :data:`BASELINES` (both
            prediction objectives among them).

    Raises:
        ValueError: ``select`` is not one of the problem's objectives.
        NoFeasibleDesign: the front is empty: no feasible excitation was found.
    """
    offset = 0.0
    if select in (PRODUCT, BASELINES):
        if not all(o in problem.objectives for o in PRODUCT_OF):
            raise ValueError(
                f"select {select!r} needs the objectives {' and '.join(PRODUCT_OF)}; got "
                f"{list(problem.objectives)}"
            )
        columns = [problem.objectives.index(o) for o in PRODUCT_OF]
        if select == BASELINES:
            offset = best_baseline(problem)
    elif select not in problem.objectives:
        raise ValueError(
            f"select must be one of the problem's objectives {list(problem.objectives)}; "
            f"got {select!r}"
        )
    else:
        columns = [problem.objectives.index(select)]
    front = np.asarray(result.front_objectives)
    if front.shape[0] == 0:
        raise NoFeasibleDesign(
            f"no feasible excitation after {result.generations} generations "
            f"({result.evaluations} evaluations); run more generations or relax the limits"
        )
    if select == BASELINES:
        score = (front[:, columns] - offset).max(axis=1)
    else:
        score = front[:, columns].sum(axis=1)
    genes = np.asarray(result.front_genes)[int(np.argmin(score))]
    excitation = problem.excitation(genes)
    return Design(excitation, problem.assess(excitation), genes)


def best_baseline(problem: ExcitationProblem) -> np.ndarray:
    """``(2,)`` the lowest ``log10_prediction_error`` and ``log10_ls_prediction_error`` over the
    flyable baselines of ``problem``'s limits and vehicle."""
    values = [
        (problem.prediction(b.q, b.dq, b.ddq), problem.ls_prediction(b.q, b.dq, b.ddq))
        for b in flyable_baselines(problem.limits, problem.vehicle).values()
    ]
    return np.min(np.array(values), axis=0)
