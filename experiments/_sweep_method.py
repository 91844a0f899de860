"""The sweep's method space: the identification method's own choices, next to the GA's.

``identify``'s default (:class:`problems.quadrotor.smooth_ga.SmoothGA`) is built from typed
fields: the :class:`~problems.quadrotor.method.IdentificationMethod`'s ``holdout``,
``regulariser`` and ``evaluation_samples``, and :meth:`SmoothGA.build`'s ``family`` (the
membership family and its order) and ``knots`` (the range of knot counts the GA chooses
from, a :class:`~problems.quadrotor.scoring.StructureSearch`). Each is one parameter of a
trial (:data:`METHOD_PARAMS`); its choices always contain the default, which is read from
those objects (:func:`default_method_params`), never written here.

A trial's identified model is what ``identify`` would deliver with the trial's method and GA:
the nested final choice (:meth:`SmoothGA.final_model`) between the GA front's best and the
class search's model, by their torque MSE on the outer part of the training flight (data
neither search saw). The trial's value per GA seed is ``log10`` of that chosen model's outer
MSE (:func:`nested_value`): the same quantity for every method (the outer part is fixed by
:data:`~problems.quadrotor.smooth_ga.NESTED_SPLIT`), where the inner scores of two methods
(another hold-out, another penalty) are not comparable. The test window stays unread.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "METHOD_PARAMS",
    "default_method_params",
    "method_choices",
    "method_options",
    "nested_value",
    "smooth_ga_for",
    "suggest_method",
]

#: The trial parameters of the method space, in suggestion order.
METHOD_PARAMS = ("family", "max_knots", "holdout", "regularisation", "evaluation_samples")
#: The cheaper hold-out the space offers beside the default: 2 of 8 blocks (25 %) held out once.
SINGLE_PART = "blocks:blocks=8,fraction=0.25,guard=0.25"
#: The smaller evaluation subset the space offers beside the default (the cases have 301-401
#: training samples, so the default's 3000 is every sample).
SMALL_SUBSET = 200


def default_method_params() -> dict[str, Any]:
    """The trial parameters of ``identify``'s default method (read from its objects)."""
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.smooth_ga import DEFAULT_KNOTS, SmoothGA

    method = IdentificationMethod()
    family = inspect.signature(SmoothGA.build).parameters["family"].default
    return {
        "family": str(family),
        "max_knots": int(DEFAULT_KNOTS.max_memberships),
        "holdout": method.holdout.spec() if method.holdout is not None else "none",
        "regularisation": method.regulariser.penalty,
        "evaluation_samples": int(method.evaluation_samples or 0),
    }


def method_choices() -> dict[str, tuple]:
    """``{parameter: choices}``, each containing the default (first-seen order, no repeats)."""
    from problems.quadrotor.class_search import DEFAULT_KNOT_COUNTS
    from problems.quadrotor.fuzzy import FAMILY_SPECS

    d = default_method_params()
    # the GA's range must hold every knot count the class search may choose (its reference
    # point is in the GA's initial population)
    lowest = max(DEFAULT_KNOT_COUNTS)
    others = {
        "family": tuple(f for f in FAMILY_SPECS if f.startswith("bspline")),
        "max_knots": tuple(range(lowest, lowest + 3)),
        "holdout": (SINGLE_PART,),
        "regularisation": ("smooth", "ridge"),
        "evaluation_samples": (SMALL_SUBSET,),
    }
    return {k: tuple(dict.fromkeys((d[k], *others[k]))) for k in METHOD_PARAMS}


def suggest_method(trial: Any) -> dict[str, Any]:
    """Sample the method parameters from an Optuna trial (categorical, so TPE models them)."""
    return {k: trial.suggest_categorical(k, list(v)) for k, v in method_choices().items()}


def method_options(params: Mapping[str, Any]) -> dict[str, Any]:
    """The :meth:`SmoothGA.build` keywords of method parameters (missing ones: the default).

    Raises:
        ValueError: a value that is not a valid field value (the message names it).
    """
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.scoring import StructureSearch
    from problems.quadrotor.smooth_ga import DEFAULT_KNOTS

    p = {**default_method_params(), **{k: v for k, v in params.items() if k in METHOD_PARAMS}}
    method = IdentificationMethod.from_options(
        holdout=p["holdout"],
        regularisation=p["regularisation"],
        evaluation_samples=int(p["evaluation_samples"]),
    )
    options = method.problem_options()
    options.pop("structure")
    return {
        **options,
        "family": str(p["family"]),
        "knots": StructureSearch(DEFAULT_KNOTS.min_memberships, int(p["max_knots"])),
    }


def smooth_ga_for(train: Any, params: Mapping[str, Any], tuned: Mapping | None, source: str):
    """The :class:`SmoothGA` of ``train`` with the method ``params`` and the problem's tuned
    options (``refine``, ``max_nfev``); the class search runs once per process and options."""
    from problems.quadrotor.smooth_ga import SmoothGA

    return SmoothGA.build(train, source=source, **method_options(params), **dict(tuned or {}))


def nested_value(nested_ga: Any, front_genes: Any, front_objectives: Any, reference_mse: float):
    """``(value, chosen, genes)`` of the nested final choice, without its refit.

    Args:
        nested_ga: the trial's :class:`~problems.quadrotor.smooth_ga.SmoothGA` or
            :class:`~problems.quadrotor.greybox_ga.GreyBoxGA`.
        front_genes, front_objectives: the GA's final front ``(n, n_genes)``, ``(n, M)``.
        reference_mse: ``nested_ga.reference_outer_mse()`` (seed-free: computed once per
            trial).

    Returns:
        ``log10`` of the chosen model's outer-part torque MSE, ``"ga"`` or the reference's
        name (``"class_search"``, ``"greybox"``), and the chosen chromosome (as
        ``nested_ga.final_model`` chooses).
    """
    pick = nested_ga.pick(front_genes, front_objectives, reference_mse)
    if pick.row >= 0:
        genes, chosen = np.asarray(front_genes)[pick.row], "ga"
    else:
        genes, chosen = nested_ga.reference_genes, nested_ga.reference_name
    return float(np.log10(max(pick.mse, 1e-300))), chosen, [int(g) for g in genes]
