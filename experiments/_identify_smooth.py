"""``experiments.identify --method smooth``: the model class chosen from the data, no GA.

Cubic B-spline memberships with local linear consequents on uniform knots; the knot count and
each entry's inputs are chosen by the blocked cross-validation error of the
smoothness-regularised fit (:func:`problems.quadrotor.class_search.search_model_class`), and
the chosen class is refitted on all the training data. Deterministic: no seed, no generations.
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

__all__ = ["run_smooth"]


def run_smooth(args, train, validation, data_source: str, truth, problem_kw: dict) -> dict:
    """Identify by the class search and write ``model.json`` and ``summary.json`` to ``--out``.

    Returns:
        The summary (also written).
    """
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
    assessed = model_assessment(model, train, validation, truth, args.validate)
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
        **assessed,
        "structure": model.structure_summary(),
        "n_linear": model.n_linear,
        "wall_seconds": wall,
        "data": data_source,
        "rigid_body": rigid_body_report(train, validation, truth, args.validate),
    }
    atomic_write_json(summary, out / "summary.json")
    mc = summary["method"]["model_class"]
    line = (
        f"model class {mc['family']}, {mc['knots']} knots, consequent order "
        f"{mc['consequent_order']}, entries {mc['entries']}; {model.n_linear} consequents; "
        + errors_text(summary)
    )
    print(line)
    print(rigid_body_line(summary["rigid_body"]))
    print(f"outputs in {out}/ (summary.json, model.json)")
    return summary
