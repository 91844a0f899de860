"""Problems the experiment commands can run, and the scalar score each one is judged by.

``quadrotor`` is the paper's identification problem on its simulated data (or a user's data set);
the others are the engine's standard test problems from :mod:`problems.benchmarks`. Every problem
gets one scalar *score*, minimised, computed from a set of objective vectors (a front):

* quadrotor: ``log10`` of the lowest mean square torque error in the set;
* a benchmark: the hypervolume gap ``1 - HV(front) / HV(true front)`` in [0, 1], with the
  problem's reference point (1 when no point of the front dominates the reference point).

The score is what the sweep minimises and what the ablation tables call "score".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["PROBLEM_NAMES", "make_problem", "score", "score_name", "true_hypervolume"]

#: Problem names accepted by ``--problem`` (the benchmarks come from problems.benchmarks).
PROBLEM_NAMES = ("quadrotor", "zdt1", "zdt2", "zdt3", "dtlz2", "deceptive-trap")

_TRUE_HV_CACHE: dict[str, float] = {}


def make_problem(name: str, options: Mapping[str, Any] | None = None):
    """Build problem ``name`` with ``options``.

    Quadrotor options: ``data`` (a DataFrame in the data-set schema) or ``data_path`` (a data-set
    file; default the paper's simulated data), ``data_sha256`` (the
    :func:`~problems.quadrotor.data.data_digest` the file's data must have: a file replaced
    during a sweep is refused), ``dt`` (paper data sample time, default 0.01), ``refine``
    (bool) and ``max_nfev``. Benchmark options are passed to the benchmark's constructor.

    Raises:
        ValueError: ``data_sha256`` is given and the data behind ``data_path`` differ.
    """
    options = dict(options or {})
    if name == "quadrotor":
        from problems.quadrotor.problem import QuadrotorProblem

        data = options.pop("data", None)
        path = options.pop("data_path", None)
        dt = options.pop("dt", 0.01)
        expected = options.pop("data_sha256", None)
        if path is not None:
            from problems.quadrotor.data import data_digest, dataset_arrays, load_dataset

            data = load_dataset(path)
            digest = data_digest(*dataset_arrays(data))
            if expected is not None and digest != expected:
                raise ValueError(
                    f"{path}: the data changed since the study recorded them (SHA-256 of t, q, "
                    f"dq, ddq, tau {expected[:12]} recorded, {digest[:12]} now)"
                )
        if data is not None:
            return QuadrotorProblem.from_dataset(data, **options)
        return QuadrotorProblem.paper(dt=dt, **options)
    from problems import benchmarks

    if name not in PROBLEM_NAMES:
        raise ValueError(f"problem must be one of {list(PROBLEM_NAMES)}; got {name!r}")
    return benchmarks.get_problem(name, **options)


def score_name(problem_name: str) -> str:
    """What :func:`score` measures, for tables and axis labels."""
    if problem_name == "quadrotor":
        return "log10 best MSE"
    return "hypervolume gap"


def true_hypervolume(problem) -> float:
    """Hypervolume of (a dense sample of) the problem's true Pareto front."""
    key = f"{type(problem).__name__}:{np.asarray(problem.reference_point).tolist()}"
    if key not in _TRUE_HV_CACHE:
        _TRUE_HV_CACHE[key] = float(problem.hypervolume(problem.true_front(2000)))
    return _TRUE_HV_CACHE[key]


def score(problem_name: str, problem, front: np.ndarray) -> float:
    """The scalar score (lower is better) of a set of objective vectors ``(n, M)``.

    Failed evaluations (NaN rows) are ignored; an empty or all-failed set scores ``+inf``.
    """
    front = np.asarray(front, dtype=float)
    if front.ndim != 2:
        raise ValueError(f"front must have shape (n, n_objectives); got shape {front.shape}")
    front = front[np.all(np.isfinite(front), axis=1)]
    if front.shape[0] == 0:
        return math.inf
    if problem_name == "quadrotor":
        return float(np.log10(max(front[:, 0].min(), 1e-300)))
    hv = float(problem.hypervolume(front))
    return float(max(1.0 - hv / true_hypervolume(problem), 0.0))
