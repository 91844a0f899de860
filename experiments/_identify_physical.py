"""``experiments.identify --method rigid-body`` and ``--method greybox`` (issue 29).

* ``rigid-body``: the white-box, least squares on the six entries of a constant body inertia
  tensor, constrained to a physically valid one (:mod:`problems.quadrotor.rigid_body`). No
  hyperparameters.
* ``greybox``: that rigid body plus a fuzzy correction regularised toward zero, the
  correction's class and strength chosen by the blocked cross-validation
  (:mod:`problems.quadrotor.greybox`); the summary says how much of the torque the correction
  carries, so a user learns whether the vehicle needs the fuzzy model.

Both are deterministic (no seed, no generations): they write ``model.json`` and
``summary.json`` to ``--out``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from experiments._cli import UserError
from experiments._identify_report import (
    errors_text,
    model_assessment,
    rigid_body_line,
    rigid_body_report,
)
from experiments._results import atomic_write_json

__all__ = ["PHYSICAL_METHODS", "run_physical", "check_physical_flags"]

#: The physics-based methods of this module.
PHYSICAL_METHODS = ("rigid-body", "greybox")
#: The method flags each takes (the others are refused).
_TAKES = {
    "rigid-body": (),
    "greybox": ("holdout", "lambdas", "evaluation_samples"),
    # the GA on the grey-box's correction (problems.quadrotor.greybox_ga): the grey-box's own
    "greybox-ga": ("holdout", "lambdas", "evaluation_samples"),
}


#: The GA's and its backend's flags (argparse dest, flag), refused too: these methods run no GA.
_GA_FLAGS = (
    ("generations", "--generations"),
    ("ranker", "--ranker"),
    ("max_nfev", "--max-nfev"),
    ("resume", "--resume"),
    ("plot", "--plot"),
    ("no_refine", "--no-refine"),
    ("backend", "--backend"),
    ("workers", "--workers"),
    ("ray_address", "--ray-address"),
    ("fail_fast", "--fail-fast"),
)


def check_physical_flags(name: str, fields, args: Any, where) -> None:
    """Refuse the GA's flags set in ``args`` and the method options in ``fields`` that
    ``name`` has no use for, in one line naming the first.

    Args:
        name: ``"rigid-body"``, ``"greybox"`` or ``"greybox-ga"`` (a GA: its flags are
            not refused).
        fields: the method options given (by a flag or the ``--config``'s ``[method]``).
        args: the parsed command line.
        where: ``field -> text`` naming where an option was given (its flag or table key).
    """
    for dest, flag in _GA_FLAGS if name in PHYSICAL_METHODS else ():
        if getattr(args, dest, None) not in (None, False):
            raise UserError(
                f"{flag}: not with --method {name} (no GA: it is fitted in one step; the GA "
                "methods are smooth-ga, generalising and paper)"
            )
    for field in fields:
        if field not in _TAKES[name]:
            takes = ", ".join("--" + f.replace("_", "-") for f in _TAKES[name]) or "none"
            raise UserError(
                f"{where(field)}: not with --method {name} (its method options: {takes})"
            )


def run_physical(
    args, name: str, train, validation, data_source: str, truth, method, lambdas=None
) -> dict[str, Any]:
    """Identify by ``name`` and write ``model.json`` and ``summary.json`` to ``--out``.

    Args:
        args: the parsed command line (``out``, ``validate``).
        name: ``"rigid-body"`` or ``"greybox"``.
        train, validation: data-set tables (``validation`` may be None).
        data_source: the training data's description.
        truth: ``(QuadrotorParams, source)`` or None.
        method: the :class:`~problems.quadrotor.method.IdentificationMethod` of the flags
            (the grey-box's hold-out and evaluation subset).
        lambdas: the grey-box's candidate strengths, or None: its own
            (:data:`~problems.quadrotor.greybox.GREYBOX_LAMBDAS`).

    Returns:
        The summary (also written).
    """
    from problems.quadrotor.greybox import GREYBOX_LAMBDAS, fit_greybox
    from problems.quadrotor.rigid_body import fit_rigid_body

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    print(f"identifying on {data_source} ({len(train)} samples): method {name}", flush=True)
    start = time.perf_counter()
    rigid = fit_rigid_body(train, provenance={"data_source": data_source})
    if name == "rigid-body":
        model, method_summary = rigid.model, {"name": name, **rigid.summary()}
    else:
        if method.holdout is None:
            raise UserError(
                "--holdout none: the grey-box chooses its correction on held-out data; give a "
                "split (e.g. folds:blocks=8)"
            )
        try:
            fit = fit_greybox(
                train,
                lambdas=GREYBOX_LAMBDAS if lambdas is None else lambdas,
                holdout=method.holdout,
                evaluation_samples=method.evaluation_samples,
                source=data_source,
            )
        except ValueError as exc:
            raise UserError(f"{data_source}: {exc}") from None
        model, method_summary = fit.model, fit.summary()
    wall = time.perf_counter() - start
    model.provenance.update({"data": data_source, "method": name})
    model.save(out / "model.json")
    summary: dict[str, Any] = {
        "method": method_summary,
        **model_assessment(model, train, validation, truth, args.validate),
        "structure": model.structure_summary(),
        "n_linear": model.n_linear,
        "wall_seconds": wall,
        "data": data_source,
        "rigid_body": rigid_body_report(train, validation, truth, args.validate, rigid),
    }
    atomic_write_json(summary, out / "summary.json")
    print(f"{name}: {model.n_linear} linear parameters; {errors_text(summary)}")
    if name == "greybox":
        print(f"{rigid_body_line(summary['rigid_body'])}\n{method_summary['verdict']}")
    print(f"outputs in {out}/ (summary.json, model.json)")
    return summary
