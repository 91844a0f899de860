"""The designed excitation as a JSON document: written atomically, validated field by field.

The document holds what reproduces the trajectory (``excitation``: duration, dt and the
``(3, K)`` amplitudes, frequencies and phases, rows phi, theta, psi, and the constant
``yaw_rate`` of the yaw ramp, 0 when absent as in documents written before it) plus its context (the
limits, the vehicle, the design's settings and assessment) for the reader. Only
``excitation`` is needed to rebuild the trajectory; :func:`load_excitation` checks it and names
the first bad field.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import fields
from pathlib import Path
from typing import Any

from evo.atomic import atomic_write
from problems.excitation.design import SineExcitation
from problems.quadrotor.physics import QuadrotorParams

__all__ = [
    "FORMAT",
    "ExcitationDocumentError",
    "excitation_document",
    "save_excitation",
    "load_excitation",
    "load_vehicle_params",
]

#: The document's ``format`` field.
FORMAT = "fuzzygenetic-excitation-1"


class ExcitationDocumentError(ValueError):
    """A parameters file that is not a valid excitation document (the message names the field)."""


def excitation_document(excitation: SineExcitation, **context: Any) -> dict:
    """The JSON-able document of ``excitation``, with ``context`` entries added beside it."""
    return {
        "format": FORMAT,
        "excitation": {
            "duration": excitation.duration,
            "dt": excitation.dt,
            "amplitudes": excitation.amplitudes.tolist(),
            "frequencies": excitation.frequencies.tolist(),
            "phases": excitation.phases.tolist(),
            "yaw_rate": excitation.yaw_rate,
        },
        **context,
    }


def save_excitation(
    excitation: SineExcitation, path: str | os.PathLike[str], **context: Any
) -> Path:
    """Write the document of ``excitation`` (and ``context``) to ``path`` atomically."""
    text = json.dumps(excitation_document(excitation, **context), indent=2, allow_nan=False)
    return atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def _fail(path: object, field: str, problem: str) -> None:
    raise ExcitationDocumentError(f"{path}: {field}: {problem}")


def _number(path: object, field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        _fail(path, field, f"must be a finite number; got {value!r}")
    return float(value)


def _read(path: str | os.PathLike[str]) -> dict:
    """The document as a JSON object of the right format."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ExcitationDocumentError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExcitationDocumentError(
            f"{path}: not JSON ({exc.msg} at line {exc.lineno})"
        ) from None
    if not isinstance(doc, dict):
        _fail(path, "(document)", f"must be a JSON object; got {type(doc).__name__}")
    if doc.get("format") != FORMAT:
        _fail(path, "format", f"must be {FORMAT!r}; got {doc.get('format')!r}")
    return doc


def load_vehicle_params(path: str | os.PathLike[str]) -> QuadrotorParams | None:
    """The rigid body a document was designed for (``vehicle.params``), or None if absent.

    Raises:
        ExcitationDocumentError: as :func:`load_excitation`, or a bad ``vehicle.params``.
    """
    vehicle = _read(path).get("vehicle")
    if vehicle is None:
        return None
    params = vehicle.get("params") if isinstance(vehicle, dict) else None
    if not isinstance(params, dict):
        _fail(path, "vehicle.params", "must be an object of physical parameters")
    names = {f.name for f in fields(QuadrotorParams)}
    unknown = sorted(set(params) - names)
    if unknown:
        _fail(path, "vehicle.params", f"unknown field(s) {unknown}; valid: {sorted(names)}")
    try:
        return QuadrotorParams(**params)
    except (TypeError, ValueError) as exc:
        raise ExcitationDocumentError(f"{path}: vehicle.params: {exc}") from None


def load_excitation(path: str | os.PathLike[str]) -> SineExcitation:
    """Read the excitation of a document written by :func:`save_excitation`.

    Raises:
        ExcitationDocumentError: the file is missing, not JSON, or a field is missing or bad.
    """
    body = _read(path).get("excitation")
    if not isinstance(body, dict):
        _fail(path, "excitation", "missing or not an object")
    values: dict[str, Any] = {}
    for name in ("duration", "dt"):
        if name not in body:
            _fail(path, f"excitation.{name}", "missing")
        values[name] = _number(path, f"excitation.{name}", body[name])
        if values[name] <= 0:
            _fail(path, f"excitation.{name}", f"must be positive; got {values[name]!r}")
    terms = None
    for name in ("amplitudes", "frequencies", "phases"):
        rows = body.get(name)
        if not isinstance(rows, list) or len(rows) != 3:
            _fail(path, f"excitation.{name}", "must be three lists (phi, theta, psi)")
        for i, row in enumerate(rows):
            if not isinstance(row, list) or not row:
                _fail(path, f"excitation.{name}[{i}]", "must be a non-empty list of numbers")
            if terms is not None and len(row) != terms:
                _fail(path, f"excitation.{name}[{i}]", f"has {len(row)} terms; expected {terms}")
            terms = len(row)
            for k, v in enumerate(row):
                _number(path, f"excitation.{name}[{i}][{k}]", v)
        values[name] = rows
    if "yaw_rate" in body:  # documents before the yaw ramp have none: no ramp
        values["yaw_rate"] = _number(path, "excitation.yaw_rate", body["yaw_rate"])
    try:
        return SineExcitation(**values)
    except ValueError as exc:
        raise ExcitationDocumentError(f"{path}: excitation: {exc}") from None
