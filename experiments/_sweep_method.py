"""The sweep's method space: the identification method's own choices, next to the GA's.

Two GA methods can be tuned (``sweep --method``, :data:`SWEEP_METHODS`), each with a nested
final choice against a deterministic reference on training data only
(:mod:`problems.quadrotor.nested_choice`):

- ``greybox-ga`` (the default, :class:`problems.quadrotor.greybox_ga.GreyBoxGA`): the GA on
  the grey-box's correction. Its fields (:data:`GREYBOX_GA_PARAMS`): the range of knot counts
  (``max_knots``), the correction's strength grid (``lambdas``, a decade range of
  :data:`LAMBDA_GRIDS`), the blocked cross-validation's blocks (``holdout``) and the
  evaluation subset. They reach the delivered model through the GA's problem *and* the
  deterministic grey-box it is compared with (the same options), so they can change the test
  error even where the nested choice keeps the reference.
- ``smooth-ga`` (:class:`problems.quadrotor.smooth_ga.SmoothGA`): the GA on the smooth class,
  built from typed fields: the :class:`~problems.quadrotor.method.IdentificationMethod`'s
  ``holdout``, ``regulariser`` and ``evaluation_samples``, and :meth:`SmoothGA.build`'s
  ``family`` and ``knots`` (:data:`SMOOTH_GA_PARAMS`).

The functions take the method's name (default ``"smooth-ga"``, what the older callers mean:
the ablation, the transfer benchmark); the sweep passes its spec's
(:attr:`~experiments._problems.QuadrotorSpec.sweep_method`, default
:data:`DEFAULT_SWEEP_METHOD`). Each field is one parameter of a trial; its choices always contain the default, which is read
from the method's objects (:func:`default_method_params`), never written here.

A trial's identified model is what ``identify --method M`` would deliver with the trial's
method and GA: the nested final choice between the GA front's best and the reference, by their
torque MSE on the outer part of the training flight (data neither search saw). The trial's
value per GA seed is ``log10`` of that chosen model's outer MSE (:func:`nested_value`): the
same quantity for every configuration (the outer part is fixed by
:data:`~problems.quadrotor.nested_choice.NESTED_SPLIT`), where the inner scores of two
configurations (another hold-out, another penalty) are not comparable. The test window stays
unread.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_SWEEP_METHOD",
    "LAMBDA_GRIDS",
    "METHOD_PARAMS",
    "SWEEP_METHODS",
    "default_method_params",
    "method_choices",
    "method_options",
    "method_params",
    "nested_ga_for",
    "nested_value",
    "smooth_ga_for",
    "suggest_method",
]

#: The GA methods the sweep tunes, the default first.
SWEEP_METHODS = ("greybox-ga", "smooth-ga")
DEFAULT_SWEEP_METHOD = SWEEP_METHODS[0]
#: The smooth-class GA's trial parameters, in suggestion order.
SMOOTH_GA_PARAMS = ("family", "max_knots", "holdout", "regularisation", "evaluation_samples")
#: The grey-box GA's trial parameters, in suggestion order.
GREYBOX_GA_PARAMS = ("max_knots", "lambdas", "holdout", "evaluation_samples")
#: Every method parameter (what :func:`experiments._search_space.split_options` separates).
METHOD_PARAMS = tuple(dict.fromkeys(SMOOTH_GA_PARAMS + GREYBOX_GA_PARAMS))
#: The cheaper hold-out the space offers beside the default: 2 of 8 blocks (25 %) held out once.
SINGLE_PART = "blocks:blocks=8,fraction=0.25,guard=0.25"
#: The smaller evaluation subset the space offers beside the default (the cases have 301-401
#: training samples, so the default's 3000 is every sample).
SMALL_SUBSET = 200
#: The grey-box's strength grids the space offers: decades ``10^lo`` to ``10^hi`` (the
#: default :data:`~problems.quadrotor.greybox.GREYBOX_LAMBDAS` is ``"-7:2"``, read from it).
LAMBDA_GRIDS = ("-7:2", "-4:5", "-10:-1", "-2:7")
#: The cross-validations the grey-box space offers beside its default (8 blocks).
GREYBOX_HOLDOUTS = ("folds:blocks=4,guard=0.25", "folds:blocks=16,guard=0.25")


def method_params(method: str = "smooth-ga") -> tuple[str, ...]:
    """The trial parameters of ``method`` (one of :data:`SWEEP_METHODS`).

    Raises:
        ValueError: an unknown method (the message lists the valid ones).
    """
    if method == "smooth-ga":
        return SMOOTH_GA_PARAMS
    if method == "greybox-ga":
        return GREYBOX_GA_PARAMS
    raise ValueError(f"method must be one of {list(SWEEP_METHODS)}; got {method!r}")


def _lambda_grid(text: str) -> tuple[float, ...]:
    """``"lo:hi"`` -> the decades ``10^lo .. 10^hi``."""
    try:
        lo, hi = (int(v) for v in str(text).split(":"))
    except ValueError:
        raise ValueError(
            f"lambdas must be a decade range LO:HI such as -7:2; got {text!r}"
        ) from None
    if hi < lo:
        raise ValueError(f"lambdas {text!r}: HI must be >= LO")
    return tuple(10.0**k for k in range(lo, hi + 1))


def _greybox_defaults() -> dict[str, Any]:
    from problems.quadrotor.greybox import GREYBOX_LAMBDAS
    from problems.quadrotor.greybox_ga import DEFAULT_KNOTS, GreyBoxGA
    from problems.quadrotor.scoring import HoldoutSplit

    exps = [round(float(np.log10(v))) for v in GREYBOX_LAMBDAS]
    ev = inspect.signature(GreyBoxGA.build).parameters["evaluation_samples"].default
    return {
        "max_knots": int(DEFAULT_KNOTS.max_memberships),
        "lambdas": f"{min(exps)}:{max(exps)}",
        "holdout": HoldoutSplit().spec(),
        "evaluation_samples": int(ev or 0),
    }


def default_method_params(method: str = "smooth-ga") -> dict[str, Any]:
    """The trial parameters of ``identify --method method``'s defaults (read from its
    objects)."""
    if method_params(method) is GREYBOX_GA_PARAMS:
        return _greybox_defaults()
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


def method_choices(method: str = "smooth-ga") -> dict[str, tuple]:
    """``{parameter: choices}``, each containing the default (first-seen order, no repeats)."""
    from problems.quadrotor.class_search import DEFAULT_KNOT_COUNTS
    from problems.quadrotor.fuzzy import FAMILY_SPECS

    d = default_method_params(method)
    if method_params(method) is GREYBOX_GA_PARAMS:
        grey = {
            "max_knots": (3, 4, 5),
            "lambdas": LAMBDA_GRIDS,
            "holdout": GREYBOX_HOLDOUTS,
            "evaluation_samples": (1000,),
        }
        return {k: tuple(dict.fromkeys((d[k], *grey[k]))) for k in GREYBOX_GA_PARAMS}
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
    return {k: tuple(dict.fromkeys((d[k], *others[k]))) for k in SMOOTH_GA_PARAMS}


def suggest_method(trial: Any, method: str = "smooth-ga") -> dict[str, Any]:
    """Sample the method parameters from an Optuna trial (categorical, so TPE models them)."""
    return {k: trial.suggest_categorical(k, list(v)) for k, v in method_choices(method).items()}


def method_options(params: Mapping[str, Any], method: str = "smooth-ga") -> dict[str, Any]:
    """The ``build`` keywords (:meth:`SmoothGA.build`, :meth:`GreyBoxGA.build`) of method
    parameters (missing ones: the default).

    Raises:
        ValueError: a value that is not a valid field value (the message names it).
    """
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.scoring import StructureSearch
    from problems.quadrotor.smooth_ga import DEFAULT_KNOTS

    names = method_params(method)
    p = {**default_method_params(method), **{k: v for k, v in params.items() if k in names}}
    if names is GREYBOX_GA_PARAMS:
        from problems.quadrotor.greybox_ga import DEFAULT_KNOTS as GREY_KNOTS

        ev = int(p["evaluation_samples"])
        return {
            "knots": StructureSearch(GREY_KNOTS.min_memberships, int(p["max_knots"])),
            "lambdas": _lambda_grid(p["lambdas"]),
            "holdout": IdentificationMethod.from_options(holdout=p["holdout"]).holdout,
            "evaluation_samples": ev if ev > 0 else None,
        }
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
    options (``refine``, ``max_nfev``)."""
    return nested_ga_for(train, params, tuned, source, "smooth-ga")


def nested_ga_for(
    train: Any,
    params: Mapping[str, Any],
    tuned: Mapping | None,
    source: str,
    method: str = "smooth-ga",
):
    """The nested-choice GA of ``method`` (:class:`SmoothGA`, :class:`GreyBoxGA`) on
    ``train`` with the method ``params`` and (smooth-ga) the tuned refinement options."""
    options = method_options(params, method)
    if method == "greybox-ga":
        from problems.quadrotor.greybox_ga import GreyBoxGA

        return GreyBoxGA.build(train, source=source, **options)
    from problems.quadrotor.smooth_ga import SmoothGA

    return SmoothGA.build(train, source=source, **options, **dict(tuned or {}))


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
