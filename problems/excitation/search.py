"""Run the design: the GA on an :class:`ExcitationProblem`, and the design chosen from its front."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import evo
from evo.config import GAConfig, Termination
from problems.excitation.assessment import ExcitationAssessment
from problems.excitation.design import SineExcitation
from problems.excitation.problem import ExcitationProblem

__all__ = ["Design", "NoFeasibleDesign", "design_excitation"]


class NoFeasibleDesign(ValueError):
    """The run ended without any feasible excitation."""


@dataclass(frozen=True)
class Design:
    """The chosen excitation with its assessment and the run it came from.

    Attributes:
        excitation: the design.
        assessment: its criteria, extremes and violations.
        genes: ``(n_genes,)`` its genes.
        result: the GA run (its ``front_genes`` hold only feasible designs).
    """

    excitation: SineExcitation
    assessment: ExcitationAssessment
    genes: np.ndarray
    result: Any


def design_excitation(
    problem: ExcitationProblem,
    *,
    config: GAConfig,
    termination: Termination,
    seed: int = 0,
    select: str = "d-optimal",
    backend: Any | None = None,
) -> Design:
    """Evolve ``problem`` and choose the front member that minimises objective ``select``.

    Args:
        problem: the design problem.
        config, termination, seed, backend: as :func:`evo.run`.
        select: one of ``problem.objectives`` (``"condition"``, ``"d-optimal"`` or
            ``"prediction"``).

    Raises:
        ValueError: ``select`` is not one of the problem's objectives.
        NoFeasibleDesign: no feasible excitation was found.
    """
    if select not in problem.objectives:
        raise ValueError(
            f"select must be one of the problem's objectives {list(problem.objectives)}; "
            f"got {select!r}"
        )
    result = evo.run(
        problem=problem, config=config, termination=termination, seed=seed, backend=backend
    )
    front = np.asarray(result.front_objectives)
    if front.shape[0] == 0:
        raise NoFeasibleDesign(
            f"no feasible excitation after {result.generations} generations "
            f"({result.evaluations} evaluations); run more generations or relax the limits"
        )
    genes = np.asarray(result.front_genes)[
        int(np.argmin(front[:, problem.objectives.index(select)]))
    ]
    excitation = problem.excitation(genes)
    return Design(excitation, problem.assess(excitation), genes, result)
