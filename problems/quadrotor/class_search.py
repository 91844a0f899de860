"""Choosing the model class from the data: knots per partition and the inputs of each entry.

A model class (:class:`ModelClass`) is a membership family, the number of knots of every
partition (uniform knots: no chromosome), the consequent order and the entry structure (which
of phi, theta each entry of D depends on). Each candidate is scored by the blocked
cross-validation error of its smoothness-regularised fit
(:func:`~problems.quadrotor.scoring.generalising.evaluate_generalising` without refinement, the
strength chosen per candidate by the same cross-validation): a criterion that no optimiser has
been tuned on, computed in a fraction of a second per candidate.

:func:`search_model_class` is deterministic (no random numbers, so no seed and no run length
to depend on):

1. every knot count of ``knot_counts`` on the full structure (every entry on phi and theta),
   the lowest cross-validation error wins;
2. backward elimination of inputs: each entry's inputs are dropped one at a time (an entry
   with one input becomes a constant), and the single change that lowers the cross-validation
   error most is kept, until none lowers it by more than ``min_gain`` (relative). The paper's
   structure (D11, D12 constant, D13 of theta, D22 of phi) is one point of this space.

The final model is the chosen class refitted on all the training data at its chosen strength.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from problems.quadrotor.fuzzy import (
    FULL_ENTRIES,
    Entry,
    FuzzyInertiaModel,
    MembershipFamily,
    entries_spec,
    parse_family,
    uniform_genes,
)
from problems.quadrotor.physics import data_digest, dataset_arrays
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring import evaluate_generalising

__all__ = ["ModelClass", "ClassScore", "ClassChoice", "score_class", "search_model_class"]

#: The knot counts tried by default (2: no interior knot, 4 cubic memberships per input).
DEFAULT_KNOT_COUNTS = (2, 3, 4)


@dataclass(frozen=True)
class ModelClass:
    """A model class with uniform knots.

    Attributes:
        family: the membership family.
        knots: knots per partition ``K`` (``K - 2`` interior).
        consequent_order: 1 (local linear) or 0 (constants).
        entries: the entry structure.
    """

    family: MembershipFamily
    knots: int
    consequent_order: int
    entries: tuple[Entry, ...]

    def problem_options(self) -> dict[str, Any]:
        """The :class:`~problems.quadrotor.problem.QuadrotorProblem` options of this class."""
        return {
            "memberships": self.knots,
            "entries": self.entries,
            "family": self.family,
            "consequent_order": self.consequent_order,
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": self.family.spec,
            "knots": self.knots,
            "consequent_order": self.consequent_order,
            "entries": entries_spec(self.entries),
        }


@dataclass(frozen=True)
class ClassScore:
    """A scored class: its cross-validation MSE, the chosen strength and its problem; a class
    the data cannot fit (more consequents than equations) scores ``inf`` with its ``reason``
    and no problem."""

    model_class: ModelClass
    cv_mse: float
    regularisation: float
    problem: Any = field(repr=False, compare=False)
    reason: str = ""


@dataclass(frozen=True)
class ClassChoice:
    """The result of :func:`search_model_class`: the chosen class, its refitted model and
    every scored candidate in the order tried."""

    best: ClassScore
    model: FuzzyInertiaModel
    trials: tuple[ClassScore, ...]


def score_class(train: Any, model_class: ModelClass, **problem_kw: Any) -> ClassScore:
    """The cross-validation error of ``model_class``'s regularised fit with uniform knots.

    Args:
        train: a data-set table (:mod:`problems.quadrotor.physics.data`).
        model_class: the class.
        **problem_kw: further options of
            :meth:`~problems.quadrotor.problem.QuadrotorProblem.generalising` (``holdout``,
            ``regulariser``, ``evaluation_samples``, ``source``).
    """
    try:
        problem = QuadrotorProblem.generalising(
            train, **model_class.problem_options(), **problem_kw
        )
    except ValueError as exc:
        if "linear parameters" not in str(exc):  # only too large a class is a score
            raise
        return ClassScore(model_class, float("inf"), float("nan"), None, str(exc))
    data = problem.split_data
    genes = uniform_genes(data.full.n_partitions, data.structure)
    ev = evaluate_generalising(genes, data, refine=False)
    cv = float(ev.objectives[0]) if not ev.degenerate else float("inf")
    return ClassScore(model_class, cv, float(ev.regularisation), problem)


def _drops(entries: tuple[Entry, ...]) -> list[tuple[Entry, ...]]:
    """Every structure with one input of one entry removed (at least one input stays)."""
    out = []
    if sum(len(e.inputs) for e in entries) <= 1:
        return out
    for i, e in enumerate(entries):
        for m in e.inputs:
            smaller = replace(e, inputs=tuple(x for x in e.inputs if x != m))
            out.append(entries[:i] + (smaller,) + entries[i + 1 :])
    return out


def search_model_class(
    train: Any,
    family: MembershipFamily | str = "bspline4",
    knot_counts: Sequence[int] = DEFAULT_KNOT_COUNTS,
    consequent_order: int = 1,
    entries: Sequence[Entry] = FULL_ENTRIES,
    prune: bool = True,
    min_gain: float = 0.0,
    **problem_kw: Any,
) -> ClassChoice:
    """Choose knots and entry structure by cross-validation (module docstring).

    Args:
        train: a data-set table.
        family: the membership family (a name of :data:`~.families.FAMILY_SPECS` or one).
        knot_counts: knot counts to try (each >= 2).
        consequent_order: 1 or 0.
        entries: the starting entry structure (default every entry on phi and theta).
        prune: run the backward elimination of inputs.
        min_gain: a change must lower the cross-validation MSE by more than this fraction.
        **problem_kw: passed to :func:`score_class`.

    Returns:
        The :class:`ClassChoice`.
    """
    fam = parse_family(family)
    if not knot_counts:
        raise ValueError("knot_counts must hold at least one knot count")
    # The search is deterministic given the data and the options, and it costs tens of fold
    # fits per class (30 s on a 400-sample case): a sweep or an ablation builds the same
    # problem for every GA run, so each process runs it once per data set and options.
    key = (
        data_digest(*dataset_arrays(train)),
        fam.spec,
        tuple(int(k) for k in knot_counts),
        consequent_order,
        repr(tuple(entries)),
        bool(prune),
        float(min_gain),
        repr(sorted(problem_kw.items())),
    )
    if key not in _SEARCHES:
        if len(_SEARCHES) >= _MAX_CACHED_SEARCHES:
            _SEARCHES.pop(next(iter(_SEARCHES)))
        _SEARCHES[key] = _search(
            train, fam, knot_counts, consequent_order, entries, prune, min_gain, problem_kw
        )
    return _SEARCHES[key]


#: Searches already run in this process (oldest first), by data digest and options.
_SEARCHES: dict[tuple, ClassChoice] = {}
_MAX_CACHED_SEARCHES = 4


def _search(
    train: Any,
    fam: MembershipFamily,
    knot_counts: Sequence[int],
    consequent_order: int,
    entries: Sequence[Entry],
    prune: bool,
    min_gain: float,
    problem_kw: dict[str, Any],
) -> ClassChoice:
    """The search itself (:func:`search_model_class`, uncached)."""
    trials: list[ClassScore] = []

    def score(mc: ModelClass) -> ClassScore:
        s = score_class(train, mc, **problem_kw)
        trials.append(s)
        return s

    start = tuple(entries)
    best = min(
        (score(ModelClass(fam, int(k), consequent_order, start)) for k in knot_counts),
        key=lambda s: s.cv_mse,
    )
    while prune:
        candidates = [
            score(replace(best.model_class, entries=e)) for e in _drops(best.model_class.entries)
        ]
        if not candidates:
            break
        top = min(candidates, key=lambda s: s.cv_mse)
        if not top.cv_mse < best.cv_mse * (1.0 - min_gain):
            break
        best = top
    if best.problem is None:
        raise ValueError(f"no model class of the search fits the data: {best.reason}")
    data = best.problem.split_data
    genes = uniform_genes(data.full.n_partitions, data.structure)
    provenance = {"model_class": best.model_class.to_dict(), "cv_mse": best.cv_mse}
    model = best.problem.refit(genes, best.regularisation, provenance)
    return ClassChoice(best, model, tuple(trials))
