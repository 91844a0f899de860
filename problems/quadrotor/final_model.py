"""The end of an identification: the final model from the chosen genes.

:func:`fit_model` is the paper's (training-fit) final model: the genes evaluated once more on the
whole training set, with the refinement, and the identified model made of the result.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from problems.quadrotor.fuzzy import FuzzyInertiaModel
from problems.quadrotor.scoring import OBJECTIVE_NAMES, evaluate_chromosome
from problems.quadrotor.solve import TrainingData

__all__ = ["fit_model"]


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
    return FuzzyInertiaModel(reg.entries, reg.structure, reg.ranges, ev.breakpoints, ev.c, prov)
