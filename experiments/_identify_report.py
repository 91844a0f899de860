"""What ``experiments.identify`` reports of a model: its errors, and the rigid-body white-box's.

Every method's summary holds the identified model's training and test errors and its D(q)
errors against a known truth (:func:`model_assessment`), and beside them the rigid-body
white-box fitted on the same training data (:func:`rigid_body_report`, issue 29): a user sees
whether the fuzzy model predicts better than six constant inertia entries.
"""

from __future__ import annotations

import sys
from typing import Any

from experiments._cli import UserError

__all__ = ["errors_text", "model_assessment", "rigid_body_report", "rigid_body_line"]


def errors_text(summary: dict[str, Any]) -> str:
    """``training error X %, test error Y %, D(q) within Z % of max |J|`` of a summary (the
    parts it has)."""
    parts = [f"training error {100 * summary['training']['relative_rms']:.3g} %"]
    if "test" in summary:
        parts.append(f"test error {100 * summary['test']['relative_rms']:.3g} %")
    if summary.get("inertia"):
        parts.append(f"D(q) within {100 * summary['inertia']['worst_scaled']:.3g} % of max |J|")
    return ", ".join(parts)


def _test_errors(model, validation, validate_path) -> dict[str, Any]:
    from problems.quadrotor.assessment import torque_errors

    try:
        return torque_errors(model, validation).to_dict()
    except ValueError as exc:  # e.g. a test set whose torques are all zero
        raise UserError(f"--validate {validate_path}: {exc}") from None


def model_assessment(model, train, validation, truth, validate_path) -> dict[str, Any]:
    """``training``, ``test`` and ``test_data`` (with a test set), ``inertia`` (None without a
    truth) of ``model``; warns when its D(q) is not positive definite on the data's range.

    Args:
        model: anything with ``torque`` and ``inertia_matrix``.
        train, validation: data-set tables (``validation`` may be None).
        truth: ``(QuadrotorParams, source)`` or None.
        validate_path: the test file, for messages.
    """
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors

    out: dict[str, Any] = {"training": torque_errors(model, train).to_dict(), "inertia": None}
    if validation is not None:
        out["test"] = _test_errors(model, validation, validate_path)
        out["test_data"] = str(validate_path)
    if truth is not None:
        inertia = inertia_errors(model, truth[0], inertia_grid(train))
        out["inertia"] = {"truth": truth[1], **inertia.to_dict()}
        if not inertia.positive_definite:
            print(
                "warning: the identified D(q) is not positive definite on the data's range "
                f"(smallest eigenvalue {inertia.min_eigenvalue:.3g} kg m^2)",
                file=sys.stderr,
            )
    return out


def rigid_body_report(train, validation, truth, validate_path, fit=None) -> dict[str, Any]:
    """The rigid-body white-box on ``train`` (physically valid tensor): its tensor, whether
    the unconstrained one was valid, and its errors (:func:`model_assessment`)."""
    from problems.quadrotor.rigid_body import fit_rigid_body

    fit = fit_rigid_body(train) if fit is None else fit
    return {**fit.summary(), **model_assessment(fit.model, train, validation, truth, validate_path)}


def rigid_body_line(report: dict[str, Any]) -> str:
    """One line: the white-box's errors (for the commands' printed result)."""
    valid = (
        ""
        if report["unconstrained_valid"]
        else " (least squares gave an invalid tensor: constrained)"
    )
    return f"rigid-body white-box (6 inertia entries): {errors_text(report)}{valid}"
