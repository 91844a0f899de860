"""The fuzzy-genetic identification of the quadrotor (Nemes 2016, section 6): public interface.

One module per job; this one re-exports their public names, so
``from problems.quadrotor.identify import ...`` is all a caller needs:

- :mod:`~problems.quadrotor.solve.training`: :class:`TrainingData`, a training set with its
  regression constants;
- :mod:`~problems.quadrotor.fuzzy.genes`: the gene codec (16-bit integers <-> ``a`` per partition);
- :mod:`~problems.quadrotor.solve.linear`: QR/SVD least squares and the projected Jacobian
  (step 4);
- :mod:`~problems.quadrotor.solve.projection`: the variable-projection objective of the refinement
  (step 5);
- :mod:`~problems.quadrotor.scoring.evaluation`: :func:`evaluate_chromosome` (steps 1-7) and its
  objectives;
- :mod:`~problems.quadrotor.fuzzy.fuzzy_model`: :class:`FuzzyInertiaModel`, the identified model,
  with its JSON I/O and :func:`fit_model`.
"""

from __future__ import annotations

from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel, fit_model, load_model
from problems.quadrotor.fuzzy.genes import (
    GENE_BITS,
    GENE_MAX,
    decode_genes,
    encode_groups,
    uniform_genes,
)
from problems.quadrotor.scoring.evaluation import (
    LOG10_COND_SINGULAR,
    OBJECTIVE_NAMES,
    WORST_OBJECTIVES,
    ChromosomeEvaluation,
    evaluate_chromosome,
)
from problems.quadrotor.solve.linear import LinearSolution, projected_jacobian, solve_linear
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.training import TrainingData

__all__ = [
    "GENE_BITS",
    "GENE_MAX",
    "LOG10_COND_SINGULAR",
    "WORST_OBJECTIVES",
    "OBJECTIVE_NAMES",
    "TrainingData",
    "ChromosomeEvaluation",
    "decode_genes",
    "encode_groups",
    "uniform_genes",
    "LinearSolution",
    "solve_linear",
    "projected_jacobian",
    "Projection",
    "evaluate_chromosome",
    "FuzzyInertiaModel",
    "fit_model",
    "load_model",
]
