"""``experiments.identify --method smooth``: the model class chosen from the data, no GA.

Cubic B-spline memberships with local linear consequents on uniform knots; the knot count and
each entry's inputs are chosen by the blocked cross-validation error of the
smoothness-regularised fit (:func:`problems.quadrotor.class_search.search_model_class`), and
the chosen class is refitted on all the training data. Deterministic: no seed, no generations.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from experiments._cli import UserError
from experiments._results import atomic_write_json

__all__ = ["run_smooth"]


def run_smooth(args, train, validation, data_source: str, truth, problem_kw: dict) -> dict:
    """Identify by the class search and write ``model.json`` and ``summary.json`` to ``--out``.

    Returns:
        The summary (also written).
    """
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
    from problems.quadrotor.class_search import search_model_class

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    options = {k: v for k, v in problem_kw.items() if k not in ("refine", "max_nfev", "structure")}
    print(f"identifying on {data_source} ({len(train)} samples): method smooth", flush=True)
    start = time.perf_counter()
    try:
        choice = search_model_class(train, **options)
    except ValueError as exc:
        raise UserError(f"{data_source}: {exc}") from None
    wall = time.perf_counter() - start
    model = choice.model
    model.provenance.update({"data": data_source, "method": "smooth"})
    model.save(out / "model.json")
    training = torque_errors(model, train)
    summary: dict[str, Any] = {
        "method": {
            "name": "smooth",
            "model_class": choice.best.model_class.to_dict(),
            "cv_mse": choice.best.cv_mse,
            "regularisation": choice.best.regularisation,
            "trials": [
                {**s.model_class.to_dict(), "cv_mse": s.cv_mse, "regularisation": s.regularisation}
                for s in choice.trials
            ],
        },
        "training": training.to_dict(),
        "structure": model.structure_summary(),
        "n_linear": model.n_linear,
        "wall_seconds": wall,
        "data": data_source,
        "inertia": None,
    }
    if validation is not None:
        try:
            summary["test"] = torque_errors(model, validation).to_dict()
        except ValueError as exc:
            raise UserError(f"--validate {args.validate}: {exc}") from None
        summary["test_data"] = str(args.validate)
    if truth is not None:
        inertia = inertia_errors(model, truth[0], inertia_grid(train))
        summary["inertia"] = {"truth": truth[1], **inertia.to_dict()}
        if not inertia.positive_definite:
            print(
                "warning: the identified D(q) is not positive definite on the data's range "
                f"(smallest eigenvalue {inertia.min_eigenvalue:.3g} kg m^2)",
                file=sys.stderr,
            )
    atomic_write_json(summary, out / "summary.json")
    mc = summary["method"]["model_class"]
    line = (
        f"model class {mc['family']}, {mc['knots']} knots, consequent order "
        f"{mc['consequent_order']}, entries {mc['entries']}; {model.n_linear} consequents; "
        f"training error {100 * training.relative_rms:.3g} %"
    )
    if "test" in summary:
        line += f", test error {100 * summary['test']['relative_rms']:.3g} %"
    if summary["inertia"] is not None:
        line += f", D(q) within {100 * summary['inertia']['worst_scaled']:.3g} % of max |J|"
    print(line)
    print(f"outputs in {out}/ (summary.json, model.json)")
    return summary
