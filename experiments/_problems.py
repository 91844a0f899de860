"""Problems the experiment commands run, each described by one :class:`ProblemSpec`.

A spec is plain, picklable data (a name and fixed options) that knows how to build its problem,
how to score a front of it, and what it measures. Three kinds:

* ``quadrotor`` (:class:`QuadrotorSpec`): the identification where the GA matters. An
  identification case of :mod:`problems.quadrotor.cases` (default
  :data:`DEFAULT_CASE`: unequal inertias, a sum-of-sines excitation, 1 % training-torque
  noise), simulated on the fly, or a user's data set (``data_path``); the GA's problem of
  ``identify``'s default method (:class:`problems.quadrotor.smooth_ga.SmoothGA`: the smooth
  class on the inner part of the nested hold-out), scored by the generalising method with a
  single selection part (:func:`quadrotor_method`). Score: ``log10`` of the front's lowest held-out
  (selection-part) MSE. A case also has a test window, never used for tuning, on which an
  identified model is judged afterwards (the sweep's verdict, :mod:`experiments._sweep_verdict`).
* ``quadrotor-paper`` (:class:`PaperQuadrotorSpec`): the paper's data and training-error
  objectives: a *training-fit benchmark* (random partitions already beat the paper's target in
  generation 0), kept for reproducing earlier results. Score: ``log10`` lowest training MSE.
* a benchmark of :mod:`problems.benchmarks` (:class:`BenchmarkSpec`): score the hypervolume gap
  ``1 - HV(front) / HV(true front)`` in [0, 1] with the problem's reference point (1 when no
  point of the front dominates it).

Every score is minimised; failed evaluations (NaN rows) are ignored, and an empty or all-failed
front scores ``+inf``. :func:`problem_spec` builds a spec from a ``--problem`` name.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "BENCHMARK_NAMES",
    "DEFAULT_CASE",
    "HOLDOUT",
    "quadrotor_method",
    "PROBLEM_NAMES",
    "BenchmarkSpec",
    "PaperQuadrotorSpec",
    "ProblemSpec",
    "QuadrotorSpec",
    "problem_spec",
    "spec_class",
    "true_hypervolume",
]

BENCHMARK_NAMES = ("zdt1", "zdt2", "zdt3", "dtlz2", "deceptive-trap")
#: Names accepted by ``--problem``.
PROBLEM_NAMES = ("quadrotor", "quadrotor-paper", *BENCHMARK_NAMES)
#: The case the quadrotor problem tunes on when neither ``case`` nor ``data_path`` is given.
DEFAULT_CASE = "unequal-sines-noisy"
#: The generalising score's hold-out: a single selection part, 2 of 8 time blocks spread over
#: the flight (25 % of the training samples), the consequents fitted on the rest (about 2x
#: cheaper than the 8-fold cross-validation identify uses by default).
HOLDOUT = {"kind": "blocks", "fraction": 0.25}


@functools.cache
def quadrotor_method() -> Any:
    """The :class:`~problems.quadrotor.method.IdentificationMethod` of the quadrotor specs: the
    generalising method with the single selection part :data:`HOLDOUT`, the default smoothness
    regulariser, every sample scored (built once; the library imported on first use)."""
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.scoring import HoldoutSplit

    return IdentificationMethod(holdout=HoldoutSplit(**HOLDOUT), evaluation_samples=None)


_TRUE_HV_CACHE: dict[str, float] = {}


def _front(front: np.ndarray) -> np.ndarray:
    front = np.asarray(front, dtype=float)
    if front.ndim != 2:
        raise ValueError(f"front must have shape (n, n_objectives); got shape {front.shape}")
    return front[np.all(np.isfinite(front), axis=1)]


def _log10_lowest(front: np.ndarray) -> float:
    front = _front(front)
    if front.shape[0] == 0:
        return math.inf
    return float(np.log10(max(front[:, 0].min(), 1e-300)))


@dataclass(frozen=True)
class ProblemSpec:
    """A problem by name and fixed options (see the module docstring); subclasses say how to
    build and score it.

    Attributes:
        name: the ``--problem`` name.
        options: fixed options, JSON-able (recorded in a sweep's study: a study is never
            continued on another problem).
    """

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)

    #: what :meth:`score` measures (tables, axis labels)
    score_name = "score"
    #: whether the problem has a local refinement the sweep tunes (``refine``, ``max_nfev``)
    tunes_refinement = False
    #: whether the sweep tunes the identification method's fields (experiments._sweep_method)
    tunes_method = False
    #: whether a front's members can be judged on a test window never used for tuning
    has_test_window = False
    #: a note printed and written beside results (e.g. what kind of benchmark this is)
    label = ""
    #: the ablation's target score ("evaluations to reach the target")
    target = math.nan
    #: the fixed options this kind of problem takes (None: any, passed to the constructor)
    accepts = None
    #: generations per ablation run when ``--generations`` is not given
    ablation_generations = 200

    def build(self, tuned: Mapping[str, Any] | None = None) -> Any:
        """The problem, with ``tuned`` options (e.g. ``refine``) on top of the fixed ones."""
        raise NotImplementedError

    def score(self, problem: Any, front: np.ndarray) -> float:
        """The scalar score (lower is better) of a set of objective vectors ``(n, M)``."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """``{"problem": name, "problem_options": options}``, JSON-able."""
        return {"problem": self.name, "problem_options": dict(self.options)}


@dataclass(frozen=True)
class BenchmarkSpec(ProblemSpec):
    """A benchmark of :mod:`problems.benchmarks`; options go to its constructor."""

    score_name = "hypervolume gap"
    target = 0.5  # half the true front's hypervolume

    def build(self, tuned: Mapping[str, Any] | None = None) -> Any:
        from problems import benchmarks

        return benchmarks.get_problem(self.name, **{**self.options, **(tuned or {})})

    def score(self, problem: Any, front: np.ndarray) -> float:
        front = _front(front)
        if front.shape[0] == 0:
            return math.inf
        hv = float(problem.hypervolume(front))
        return float(max(1.0 - hv / true_hypervolume(problem), 0.0))


@dataclass(frozen=True)
class PaperQuadrotorSpec(ProblemSpec):
    """The paper's data (``dt`` option, default 0.01 s) and training-error objectives."""

    score_name = "log10 training MSE"
    tunes_refinement = True
    label = (
        "training-fit benchmark: the paper's data scored by the training error, which random "
        "partitions already bring below the paper's target in generation 0"
    )
    target = math.log10(5e-7)  # the paper's MSE
    ablation_generations = 50
    accepts = ("dt",)

    def build(self, tuned: Mapping[str, Any] | None = None) -> Any:
        from problems.quadrotor.problem import QuadrotorProblem

        options = {**self.options, **(tuned or {})}
        dt = options.pop("dt", 0.01)
        return QuadrotorProblem.paper(dt=dt, **options)

    def score(self, problem: Any, front: np.ndarray) -> float:
        return _log10_lowest(front)


@dataclass(frozen=True)
class QuadrotorSpec(ProblemSpec):
    """An identification case (option ``case``) or a data set (``data_path``, with the
    ``data_sha256`` its data must have), scored by the generalising method's held-out error.

    Raises (from :meth:`build`):
        ValueError: unknown case, or ``data_sha256`` is given and the file's data differ.
    """

    score_name = "log10 nested-choice MSE"
    tunes_method = True
    ablation_generations = 15
    accepts = ("case", "data_path", "data_sha256", "method")

    @property
    def sweep_method(self) -> str:
        """The GA method tuned (option ``method``, default
        :data:`experiments._sweep_method.DEFAULT_SWEEP_METHOD`)."""
        from experiments._sweep_method import DEFAULT_SWEEP_METHOD, method_params

        name = str(self.options.get("method", DEFAULT_SWEEP_METHOD))
        method_params(name)  # ValueError naming the valid ones
        return name

    @property
    def tunes_refinement(self) -> bool:  # type: ignore[override]
        """Only the smooth-class GA has a local refinement (``refine``, ``max_nfev``)."""
        return self.sweep_method == "smooth-ga"

    @property
    def has_test_window(self) -> bool:  # type: ignore[override]
        return "data_path" not in self.options

    @property
    def label(self) -> str:  # type: ignore[override]
        if "data_path" in self.options:
            return f"held-out error on {self.options['data_path']} (no test window)"
        return f"held-out error on case {self.case_name}; its test window is never used for tuning"

    @property
    def case_name(self) -> str | None:
        """The identification case, or None for a data set."""
        if "data_path" in self.options:
            return None
        return str(self.options.get("case", DEFAULT_CASE))

    def datasets(self) -> tuple[Any, Any]:
        """``(train_df, test_df)``; ``test_df`` is None for a data set."""
        if self.case_name is None:
            return _load_checked(self.options["data_path"], self.options.get("data_sha256")), None
        return _case_datasets(self.case_name)

    def build(self, tuned: Mapping[str, Any] | None = None) -> Any:
        """The GA's problem of the tuned method with its default fields
        (:func:`experiments._sweep_method.nested_ga_for`: the inner part of the training set;
        ``tuned`` the refinement options of smooth-ga), scored with :func:`quadrotor_method`."""
        from experiments._sweep_method import default_method_params, nested_ga_for

        train, _ = self.datasets()
        method = self.sweep_method
        source = self.case_name or str(self.options["data_path"])
        if method != "smooth-ga":
            return nested_ga_for(train, default_method_params(method), None, source, method).problem
        from problems.quadrotor.smooth_ga import SmoothGA

        extra = {k: v for k, v in self.options.items() if k not in _QUADROTOR_DATA_KEYS}
        options = quadrotor_method().problem_options()
        options.pop("structure")
        return SmoothGA.build(train, source=source, **options, **{**extra, **(tuned or {})}).problem

    def score(self, problem: Any, front: np.ndarray) -> float:
        return _log10_lowest(front)


_QUADROTOR_DATA_KEYS = ("case", "data_path", "data_sha256", "method")


@functools.lru_cache(maxsize=4)
def _case_datasets(name: str) -> tuple[Any, Any]:
    from problems.quadrotor.cases import get_case

    return get_case(name).datasets()


def _load_checked(path: str, expected: str | None) -> Any:
    from problems.quadrotor.physics import data_digest, dataset_arrays, load_dataset

    data = load_dataset(path)
    digest = data_digest(*dataset_arrays(data))
    if expected is not None and digest != expected:
        raise ValueError(
            f"{path}: the data changed since the study recorded them (SHA-256 of t, q, "
            f"dq, ddq, tau {expected[:12]} recorded, {digest[:12]} now)"
        )
    return data


def spec_class(name: str) -> type[ProblemSpec]:
    """The :class:`ProblemSpec` subclass of ``--problem name``.

    Raises:
        ValueError: unknown name (the message lists the valid ones).
    """
    if name == "quadrotor":
        return QuadrotorSpec
    if name == "quadrotor-paper":
        return PaperQuadrotorSpec
    if name in BENCHMARK_NAMES:
        return BenchmarkSpec
    raise ValueError(f"problem must be one of {list(PROBLEM_NAMES)}; got {name!r}")


def problem_spec(name: str, **options: Any) -> ProblemSpec:
    """The spec of ``--problem name`` with fixed ``options``.

    Raises:
        ValueError: unknown name (the message lists the valid ones), an option this problem
            does not take, or an unknown case.
    """
    cls = spec_class(name)
    if cls.accepts is not None:
        for key in options:
            if key not in cls.accepts:
                raise ValueError(
                    f"problem {name!r} takes the options {list(cls.accepts)}; got {key!r}"
                )
    if "case" in options:
        from problems.quadrotor.cases import get_case

        if get_case(options["case"]).log_form:  # an unknown case is an error here too
            raise ValueError(
                f"case {options['case']!r} is a flight log (its derivatives are estimated from "
                "noisy angles); the experiments take the cases with exact derivatives"
            )
    return cls(name, options)


def true_hypervolume(problem) -> float:
    """Hypervolume of (a dense sample of) the problem's true Pareto front."""
    key = f"{type(problem).__name__}:{np.asarray(problem.reference_point).tolist()}"
    if key not in _TRUE_HV_CACHE:
        _TRUE_HV_CACHE[key] = float(problem.hypervolume(problem.true_front(2000)))
    return _TRUE_HV_CACHE[key]
