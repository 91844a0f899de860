"""An evaluation budget enforced inside a generation, for the sweep's GA runs.

The engine checks ``Termination(max_evaluations=...)`` only after a whole generation, so a run
can overshoot its budget by up to one generation (all of generation 0: ``islands *
island_size`` genomes). :class:`BudgetedProblem` wraps a problem and evaluates at most
``budget`` genomes over its lifetime: within a batch the first genomes (in the engine's
deterministic order) are evaluated until the budget is spent, and the rest are returned as
failed evaluations (NaN objectives, reason "over the evaluation budget"), which rank worst and
never enter the best front. The run then stops at the end of that generation (the engine
counts those rows towards ``max_evaluations`` too). So no GA run of a sweep trial evaluates more
than ``--budget`` genomes, whatever population the trial samples.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from evo.backends.base import merge_batches
from evo.problem import EvaluationResult

__all__ = ["BudgetedProblem", "run_within_budget"]


class BudgetedProblem:
    """``problem``, evaluating at most ``budget`` genomes in total (see the module docstring).

    Args:
        problem: any :class:`evo.problem.Problem`.
        budget: evaluations allowed (>= 1).

    Attributes:
        used: genomes the wrapped problem has evaluated so far (<= budget).
    """

    def __init__(self, problem, budget: int) -> None:
        if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1:
            raise ValueError(f"budget must be an integer >= 1; got {budget!r}")
        self.problem = problem
        self.budget = int(budget)
        self.used = 0

    @property
    def layout(self):
        return self.problem.layout

    @property
    def objective_names(self):
        return self.problem.objective_names

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate the first genomes of ``genes`` ``(B, n_genes)`` within the budget, fail the rest."""
        genes = np.asarray(genes, dtype=np.int64)
        n = genes.shape[0]
        allowed = max(0, min(n, self.budget - self.used))
        if allowed == n:
            self.used += n
            return self.problem.evaluate(genes)
        over = EvaluationResult(
            objectives=np.full((n - allowed, len(self.objective_names)), np.nan),
            failed=np.ones(n - allowed, dtype=bool),
            reasons=[f"over the evaluation budget ({self.budget})"] * (n - allowed),
        )
        if allowed == 0:
            return over
        self.used += allowed
        inside = self.problem.evaluate(genes[:allowed])
        return merge_batches([inside, over], genes, [slice(0, allowed), slice(allowed, n)])


def run_within_budget(
    problem,
    config,
    generations: int,
    budget: int,
    seed: int,
    callbacks: Sequence = (),
    initial_genes=None,
) -> tuple[object, int]:
    """One GA run of ``config`` on ``problem`` that evaluates at most ``budget`` genomes.

    Args:
        problem: any :class:`evo.problem.Problem`.
        config: an :class:`evo.config.GAConfig`.
        generations: generation cap.
        budget: evaluations allowed (see :class:`BudgetedProblem`).
        seed: the GA seed.
        callbacks: per-generation callbacks of :func:`evo.run`.
        initial_genes: genomes of the initial population (:func:`evo.run`'s; e.g. the smooth
            class search's point), or None.

    Returns:
        ``(evo.RunResult, genomes evaluated)``.
    """
    import evo
    from evo.config import Termination

    budgeted = BudgetedProblem(problem, budget)
    with warnings.catch_warnings():  # genomes over the budget are failed on purpose
        warnings.filterwarnings(
            "ignore", message=".*over the evaluation budget", category=RuntimeWarning
        )
        result = evo.run(
            problem=budgeted,
            config=config,
            termination=Termination(generations=generations, max_evaluations=budget),
            seed=seed,
            callbacks=list(callbacks),
            initial_genes=initial_genes,
        )
    return result, budgeted.used
