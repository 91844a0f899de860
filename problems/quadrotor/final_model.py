"""The end of an identification: the final model, chosen from the front, refitted, assessed.

One recipe, used by ``experiments.identify``, ``experiments.model_assessment``, the benchmarks
and the excitation benchmark (through :meth:`QuadrotorProblem.final_model
<problems.quadrotor.problem.QuadrotorProblem.final_model>` and :meth:`~problems.quadrotor.
problem.QuadrotorProblem.model_of`):

1. the front's member with the lowest first objective (the held-out MSE of the generalising
   method, the training MSE of the paper's), among those with finite objectives
   (:func:`front_best`);
2. its model (:func:`model_of`): for the paper's method the genes fitted once more on the
   whole training set by minimum-norm least squares (:func:`fit_model`); for the generalising
   method the regularisation strength chosen again on the held-out part (structure decoded,
   on the evaluation subset if any), the consequents refitted on every training sample at it;
3. the held-out errors of that selection step (``selection``), reported beside the training
   and test errors by the callers, with the method that scored the run (:func:`method_summary`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from problems.quadrotor.fuzzy import FuzzyInertiaModel
from problems.quadrotor.scoring.evaluation import OBJECTIVE_NAMES, evaluate_chromosome
from problems.quadrotor.scoring.generalising import evaluate_generalising
from problems.quadrotor.solve import TrainingData

__all__ = [
    "FinalModel",
    "NoUsableModel",
    "final_model",
    "fit_model",
    "front_best",
    "method_summary",
    "model_of",
]


class NoUsableModel(ValueError):
    """No model can be made: every front member failed, or the chosen chromosome is
    degenerate (the message says why)."""


@dataclass(frozen=True)
class FinalModel:
    """The identified model of a run and where it came from.

    Attributes:
        model: the model, consequents fitted on every training sample.
        index: its row in the front.
        genes: ``(n_genes,)`` its genome (as the engine holds it).
        objectives: ``(n_objectives,)`` its objectives in the front.
        selection: the held-out errors and the strength of the selection step (generalising
            method), or None (the paper's).
    """

    model: FuzzyInertiaModel
    index: int
    genes: np.ndarray
    objectives: np.ndarray
    selection: dict[str, Any] | None


def front_best(front_objectives: Any) -> int | None:
    """Row of the member with the lowest first objective among those whose objectives are all
    finite, or None if there is none.

    Args:
        front_objectives: ``(n, n_objectives)``.
    """
    front = np.asarray(front_objectives, dtype=float)
    finite = np.flatnonzero(np.all(np.isfinite(front), axis=1)) if front.size else []
    if len(finite) == 0:
        return None
    return int(finite[int(np.argmin(front[finite, 0]))])


def model_of(
    problem: Any, genes: Any, provenance: dict | None = None
) -> tuple[FuzzyInertiaModel, dict[str, Any] | None]:
    """The model of one genome of ``problem`` (a
    :class:`~problems.quadrotor.problem.QuadrotorProblem`) and its selection step's errors.

    Raises:
        NoUsableModel: the chromosome is degenerate (e.g. an empty partition).
    """
    genes = np.asarray(genes)
    if not problem.generalising_scores:
        try:
            return fit_model(genes, problem.data, refine=False, provenance=provenance), None
        except ValueError as exc:
            raise NoUsableModel(str(exc)) from None
    data, fixed_genes = problem.resolve(genes)
    ev = evaluate_generalising(fixed_genes, data, refine=False)
    if ev.degenerate:
        raise NoUsableModel(f"the run found no usable chromosome: {ev.reason}")
    selection: dict[str, Any] = {"regularisation": ev.regularisation}
    held_y = data.selection.y if data.selection is not None else data.full.y
    if data.folds is not None or data.selection is not None:
        # the held-out errors of the GA's objectives: every sample predicted by the fit on the
        # other blocks (cross-validation), or the selection part by the fit part
        selection.update(
            kind="cross-validation" if data.folds is not None else "selection part",
            relative_rms=float(np.sqrt(ev.objectives[0] * held_y.size) / np.linalg.norm(held_y)),
            mse=float(ev.objectives[0]),
            max_abs=float(ev.objectives[1]),
            n_samples=int(held_y.size // 3),
            n_fit_samples=int(data.fit.regression.n_samples),
        )
    return problem.refit(genes, ev.regularisation, provenance), selection


def final_model(
    problem: Any, front_genes: Any, front_objectives: Any, provenance: dict | None = None
) -> FinalModel:
    """The identified model of a run's front (:func:`front_best`, then :func:`model_of`).

    Args:
        problem: the run's :class:`~problems.quadrotor.problem.QuadrotorProblem`.
        front_genes: ``(n, n_genes)`` the front's genomes.
        front_objectives: ``(n, n_objectives)`` their objectives.
        provenance: recorded in the model; the chosen member's ``objectives`` (by name) and
            ``genes`` are added.

    Raises:
        NoUsableModel: every member failed, or the chosen one is degenerate.
    """
    index = front_best(front_objectives)
    if index is None:
        raise NoUsableModel("the run found no usable chromosome: every front member failed")
    genes = np.asarray(front_genes)[index]
    objectives = np.asarray(front_objectives, dtype=float)[index]
    prov = {
        **(provenance or {}),
        "objectives": dict(zip(problem.objective_names, map(float, objectives), strict=True)),
        "genes": genes.tolist(),
    }
    model, selection = model_of(problem, genes, prov)
    return FinalModel(model, index, genes, objectives, selection)


def fit_model(
    genes: np.ndarray,
    data: TrainingData,
    refine: bool = True,
    provenance: dict | None = None,
    **kwargs: Any,
) -> FuzzyInertiaModel:
    """Evaluate ``genes`` on ``data`` and return the identified model.

    Args:
        genes: ``(data.n_genes,)`` integer genes.
        data: the training set.
        refine: run the refinement first.
        provenance: extra metadata (e.g. ``{"data_file": ..., "seed": ...}``); the genes, the
            objectives and the data source are added.
        **kwargs: passed to :func:`evaluate_chromosome`.

    Raises:
        ValueError: if the chromosome is degenerate (the reason is given).
    """
    ev = evaluate_chromosome(genes, data, refine=refine, **kwargs)
    if ev.degenerate:
        raise ValueError(f"cannot fit a model from a degenerate chromosome: {ev.reason}")
    prov = {
        "data_source": data.source,
        "input_genes": np.asarray(genes).tolist(),
        "genes": ev.genes.tolist(),
        "objectives": dict(zip(OBJECTIVE_NAMES, ev.objectives.tolist(), strict=True)),
        "start_objectives": dict(zip(OBJECTIVE_NAMES, ev.start_objectives.tolist(), strict=True)),
        "refined": ev.refined,
        "rank": ev.rank,
        "n_samples": data.regression.n_samples,
    }
    prov.update(provenance or {})
    reg = data.regression
    return FuzzyInertiaModel.from_regression(reg, ev.breakpoints, ev.c, prov)


def method_summary(
    problem: Any, selection: dict[str, Any] | None, name: str = "generalising"
) -> dict[str, Any]:
    """How ``problem`` (a :class:`~problems.quadrotor.problem.QuadrotorProblem`) scored its
    chromosomes, for a run's summary: the method's ``name`` and objectives and, for the
    generalising scoring, its hold-out split, regulariser with the strength ``selection`` chose,
    structure search, evaluation-subset size (None where there is none), membership family and
    the nested choice of :class:`~problems.quadrotor.smooth_ga.SmoothGA` (``nested``, if any)."""
    if not problem.generalising_scores:
        return {"name": "paper", "objectives": list(problem.objective_names)}
    out = {
        "name": name,
        "objectives": list(problem.objective_names),
        "holdout": problem.holdout.to_dict() if problem.holdout is not None else None,
        "regularisation": {
            "penalty": problem.regulariser.penalty,
            "lambdas": list(problem.regulariser.lambdas),
            "chosen": selection["regularisation"] if selection else None,
        },
        "structure_search": problem.structure.to_dict() if problem.structure else None,
        "evaluation_samples": (
            len(problem.evaluation_rows) if problem.evaluation_rows is not None else None
        ),
        "family": problem.family.spec,
    }
    if selection and "nested" in selection:
        out["nested"] = selection["nested"]
    return out
