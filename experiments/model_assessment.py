"""Judging a GA configuration by the quadrotor models it identifies, on a case's test window.

The sweep tunes on the held-out part of the *training* data; the case's test window (a later
window of the flight, exact torques) is only read here, after the tuning. For each GA seed the
identified model is the front's best member on the held-out error, refitted on all the
training data with its chosen regularisation (as ``experiments.identify`` does); it is judged by

* the relative RMS torque error on the test window
  (:func:`problems.quadrotor.assessment.torque_errors`);
* the worst entry's largest ``|D_ij(q) - J_ij(q)|`` over the training data's (phi, theta)
  support, as a fraction of max ``|J|`` (:func:`problems.quadrotor.assessment.inertia_errors`).

:func:`assess_genes` does this for genes recorded by a sweep trial, :func:`run_configuration`
runs a configuration first (the transfer benchmark, the ablation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from experiments._budget import run_within_budget
from experiments._problems import QuadrotorSpec

__all__ = [
    "assess_genes",
    "front_best_genes",
    "identified_model",
    "run_configuration",
    "summarise_assessment",
]


def front_best_genes(result: Any) -> list[int] | None:
    """The genes of the final front's member with the lowest first objective (the held-out
    error), or None when every member failed (:func:`problems.quadrotor.final_model.front_best`)."""
    from problems.quadrotor.final_model import front_best

    best = front_best(result.front_objectives)
    if best is None:
        return None
    return [int(g) for g in np.asarray(result.front_genes)[best]]


def identified_model(problem: Any, genes: Sequence[int]) -> Any:
    """The model of ``genes`` on a generalising :class:`QuadrotorProblem`
    (:meth:`~problems.quadrotor.problem.QuadrotorProblem.model_of`: the chromosome's
    regularisation chosen on the selection part, consequents refitted on all the training data).

    Raises:
        ValueError: the chromosome is degenerate (e.g. an empty partition).
    """
    model, _ = problem.model_of(np.asarray(genes))
    return model


def assess_genes(
    spec: QuadrotorSpec,
    genes_per_seed: Sequence[Sequence[int] | None],
    tuned: Mapping | None = None,
) -> dict[str, Any]:
    """Test-window and D(q) errors of the models of ``genes_per_seed`` (one per GA seed).

    Args:
        spec: a quadrotor case (``spec.has_test_window``).
        genes_per_seed: the chromosome each GA run identified (None: the run found none; it
            counts as an infinite error).
        tuned: the trial's problem options (they do not change the refit, only the problem
            built to hold the data).

    Returns:
        ``{"test_relative_rms": [...], "inertia_worst_scaled": [...]}`` per seed, and their
        means ``mean_test_relative_rms``, ``mean_inertia_worst_scaled``.
    """
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
    from problems.quadrotor.cases import get_case

    if not spec.has_test_window:
        raise ValueError(f"problem {spec.name!r} ({spec.label}) has no test window")
    train, test = spec.datasets()
    problem = spec.build(tuned)
    params = get_case(spec.case_name).params
    grid = inertia_grid(train)
    test_rms, inertia = [], []
    for genes in genes_per_seed:
        try:
            model = None if genes is None else identified_model(problem, genes)
        except ValueError:
            model = None
        if model is None:
            test_rms.append(float("inf"))
            inertia.append(float("inf"))
            continue
        test_rms.append(torque_errors(model, test).relative_rms)
        inertia.append(inertia_errors(model, params, grid).worst_scaled)
    return summarise_assessment(test_rms, inertia)


def summarise_assessment(test_rms: Sequence[float], inertia: Sequence[float]) -> dict[str, Any]:
    """Per-seed lists and their means (see :func:`assess_genes`)."""
    return {
        "test_relative_rms": [float(v) for v in test_rms],
        "inertia_worst_scaled": [float(v) for v in inertia],
        "mean_test_relative_rms": float(np.mean(test_rms)),
        "mean_inertia_worst_scaled": float(np.mean(inertia)),
    }


def run_configuration(
    spec: QuadrotorSpec,
    config: Any,
    tuned: Mapping | None,
    generations: int,
    budget: int,
    seeds: Sequence[int],
) -> dict[str, Any]:
    """Run ``config`` on the case for each seed (within ``budget`` evaluations) and assess the
    identified models (:func:`assess_genes`); adds ``holdout_log10_mse`` per seed."""
    problem = spec.build(tuned)
    genes, scores = [], []
    for seed in seeds:
        result, _ = run_within_budget(problem, config, generations, budget, seed)
        scores.append(spec.score(problem, result.front_objectives))
        genes.append(front_best_genes(result))
    out = assess_genes(spec, genes, tuned)
    out["holdout_log10_mse"] = [float(s) for s in scores]
    return out
