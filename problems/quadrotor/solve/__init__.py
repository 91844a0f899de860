"""The linear algebra of the identification: the training system, its least-squares solvers,
the regularisation and the variable-projection objective.

The third stage of :mod:`problems.quadrotor`: it builds on :mod:`~problems.quadrotor.physics`
and :mod:`~problems.quadrotor.fuzzy`.

- :mod:`.training`: :class:`TrainingData`, a data set with its regression constants;
- :mod:`.linear`: Householder QR + SVD / rank-revealing QR least squares, projected Jacobian;
- :mod:`.regularisation`: smoothness / ridge penalties, the strength by cross-validation or GCV;
- :mod:`.penalised`: :class:`PenalisedSystem`, the augmented system ``[A; w L] c = [y; 0]``;
- :mod:`.normal_equations`: its solution by Cholesky of the normal equations (QR fallback);
- :mod:`.projection`: :class:`Projection`, the variable-projection residual and Jacobian.
"""

from problems.quadrotor.solve.linear import (
    LOG10_COND_SINGULAR,
    LinearSolution,
    projected_jacobian,
    solve_linear,
)
from problems.quadrotor.solve.normal_equations import solve_penalised
from problems.quadrotor.solve.penalised import PenalisedSystem
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.regularisation import (
    DEFAULT_LAMBDAS,
    PENALTIES,
    CrossValidationWork,
    Regulariser,
    choose_lambda_cv,
    column_scale,
    penalty_matrix,
)
from problems.quadrotor.solve.training import TrainingData

__all__ = [
    "DEFAULT_LAMBDAS",
    "LOG10_COND_SINGULAR",
    "PENALTIES",
    "CrossValidationWork",
    "LinearSolution",
    "PenalisedSystem",
    "Projection",
    "Regulariser",
    "TrainingData",
    "choose_lambda_cv",
    "column_scale",
    "penalty_matrix",
    "projected_jacobian",
    "solve_linear",
    "solve_penalised",
]
