"""The design chosen from a GA run's front: the feasible member best on one objective, or on
the product of the two expected prediction errors (``"product"``: the lowest sum of
``log10_prediction_error`` and ``log10_ls_prediction_error``, a design for the default
identification and for uniform + least squares at once, with no weight to choose).

The run itself belongs to its caller (``experiments.design_excitation``, the excitation
benchmark): a problem package describes and scores designs, it never drives the engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from problems.excitation.assessment import ExcitationAssessment
from problems.excitation.design import SineExcitation
from problems.excitation.problem import ExcitationProblem

__all__ = ["PRODUCT", "Design", "NoFeasibleDesign", "choose_design"]

#: The ``select`` of the product of the two prediction objectives, and those objectives.
PRODUCT = "product"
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
            ``"prediction"``, ``"uniform-ls"``), or :data:`PRODUCT` (both prediction
            objectives among them).

    Raises:
        ValueError: ``select`` is not one of the problem's objectives.
        NoFeasibleDesign: the front is empty: no feasible excitation was found.
    """
    if select == PRODUCT:
        if not all(o in problem.objectives for o in PRODUCT_OF):
            raise ValueError(
                f"select {PRODUCT!r} needs the objectives {' and '.join(PRODUCT_OF)}; got "
                f"{list(problem.objectives)}"
            )
        columns = [problem.objectives.index(o) for o in PRODUCT_OF]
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
    genes = np.asarray(result.front_genes)[int(np.argmin(front[:, columns].sum(axis=1)))]
    excitation = problem.excitation(genes)
    return Design(excitation, problem.assess(excitation), genes)
