"""How a chromosome is scored: the paper's training fit, the hold-out split, the generalising
evaluation, the structure search, the evaluation subset and the streamed refit.

The fourth stage of :mod:`problems.quadrotor`: it builds on the three below
(:mod:`~problems.quadrotor.physics`, :mod:`~problems.quadrotor.fuzzy`,
:mod:`~problems.quadrotor.solve`).

- :mod:`.evaluation`: :func:`evaluate_chromosome`, the paper's steps 1-7;
- :mod:`.holdout`: :class:`HoldoutSplit`, time-blocked fit / selection parts;
- :mod:`.generalising`: :func:`evaluate_generalising` (hold-out errors of the regularised fit),
  :class:`SplitData`, :func:`refit_model`;
- :mod:`.structure`: :class:`StructureSearch`, count genes choosing the memberships;
- :mod:`.sample_subset`: :func:`evaluation_subset` of a long log;
- :mod:`.streamed`: :func:`streamed_refit`, the final model from chunks of samples.
"""

from problems.quadrotor.scoring.evaluation import (
    MAX_NFEV,
    OBJECTIVE_NAMES,
    WORST_OBJECTIVES,
    ChromosomeEvaluation,
    evaluate_chromosome,
    group_breakpoints,
)
from problems.quadrotor.scoring.generalising import (
    HOLDOUT_OBJECTIVE_NAMES,
    SplitData,
    evaluate_generalising,
    refit_model,
)
from problems.quadrotor.scoring.holdout import HOLDOUT_KINDS, HoldoutSplit, parse_holdout
from problems.quadrotor.scoring.sample_subset import evaluation_subset
from problems.quadrotor.scoring.streamed import streamed_refit
from problems.quadrotor.scoring.structure import COMPLEXITY_OBJECTIVE, StructureSearch

__all__ = [
    "COMPLEXITY_OBJECTIVE",
    "HOLDOUT_KINDS",
    "HOLDOUT_OBJECTIVE_NAMES",
    "MAX_NFEV",
    "OBJECTIVE_NAMES",
    "WORST_OBJECTIVES",
    "ChromosomeEvaluation",
    "HoldoutSplit",
    "SplitData",
    "StructureSearch",
    "evaluate_chromosome",
    "evaluate_generalising",
    "group_breakpoints",
    "evaluation_subset",
    "parse_holdout",
    "refit_model",
    "streamed_refit",
]
