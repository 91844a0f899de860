"""Reading an identified model's JSON document, validated like a data set.

:meth:`problems.quadrotor.fuzzy.fuzzy_model.FuzzyInertiaModel.from_dict` and ``load_model`` accept a
``model.json`` only if every field is what :meth:`FuzzyInertiaModel.to_dict` writes: integers
given as JSON integers (never ``"5"`` or ``5.9``: nothing is truncated), a non-empty list of
distinct entries with in-range indices, normalisation ranges within the data's angle limit
(``|lo|, |hi| <=`` :data:`~problems.quadrotor.physics.data.MAX_ANGLE`) and, for a used
coordinate, at least :data:`~problems.quadrotor.fuzzy.regression.MIN_RANGE_WIDTH` wide (so
normalising never overflows), breakpoints in
[0, 1] and non-decreasing, consequents finite with ``|c| <=`` :data:`MAX_CONSEQUENT`. Anything
else raises one :class:`ModelError` naming the file and the field. A file that is not UTF-8,
not JSON, or nested deeper than :data:`MAX_DEPTH` is refused the same way.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from problems.quadrotor.fuzzy.families import MembershipFamily, parse_family
from problems.quadrotor.fuzzy.regression import (
    COORDINATES,
    MIN_RANGE_WIDTH,
    Entry,
    entry_shapes,
)
from problems.quadrotor.physics.data import MAX_ANGLE

__all__ = ["ModelError", "MAX_CONSEQUENT", "MAX_DEPTH", "read_document", "parse_document"]

#: The largest |consequent| accepted: torques of a model beyond it are meaningless (the
#: consequents of real models are inertias and their slopes, of order 1e-3 to 1e2 kg m^2).
MAX_CONSEQUENT = 1e100
#: The deepest nesting of lists and objects accepted in a model file (a model has 4 levels;
#: provenance may add a few).
MAX_DEPTH = 32


class ModelError(ValueError):
    """A model document is malformed or cannot be read; the message names the file and field."""


def _depth_ok(text: str) -> bool:
    """Whether the JSON text nests lists and objects at most :data:`MAX_DEPTH` deep (strings
    skipped), checked before parsing so a hostile file never reaches the recursive parser."""
    depth, in_string, escaped = 0, False, False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                return False
        elif ch in "]}":
            depth -= 1
    return True


def read_document(path: str | os.PathLike) -> Any:
    """Parse the JSON file ``path``; :class:`ModelError` (naming it) if it cannot be."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: not a UTF-8 text file (byte {exc.start})") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not _depth_ok(text):
        raise ModelError(f"{path}: nested more than {MAX_DEPTH} levels deep; not a model file")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ModelError(f"{path}: not valid JSON ({exc})") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise ModelError(f"{path}: not a model file ({str(exc).split(';')[0]})") from None


def _fail(source: str, field: str, problem: str) -> None:
    raise ModelError(f"{source}: {field}: {problem}")


def _get(d: Any, key: str, source: str, field: str, kind: type | tuple) -> Any:
    if not isinstance(d, dict):
        _fail(source, field.rsplit(".", 1)[0], f"must be a JSON object; got {type(d).__name__}")
    if key not in d:
        _fail(source, field, "missing")
    value = d[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        _fail(source, field, f"must be a JSON {names}; got {value!r}")
    return value


def _integer(value: Any, source: str, field: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        _fail(source, field, f"must be a JSON integer; got {value!r}")
    if value < low or (high is not None and value > high):
        span = f">= {low}" if high is None else f"in [{low}, {high}]"
        _fail(source, field, f"must be an integer {span}; got {value}")
    return value


def _numbers(values: Any, source: str, field: str) -> list[float]:
    if not isinstance(values, list):
        _fail(source, field, f"must be a list of numbers; got {type(values).__name__}")
    out = []
    for k, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            _fail(source, f"{field}[{k}]", f"must be a finite number; got {v!r}")
        out.append(float(v))
    return out


def _entries(structure: dict, source: str) -> list[Entry]:
    items = _get(structure, "entries", source, "structure.entries", list)
    if not items:
        _fail(source, "structure.entries", "is empty; a model has at least one entry")
    entries, names, indices = [], set(), set()
    for k, item in enumerate(items):
        field = f"structure.entries[{k}]"
        name = _get(item, "name", source, f"{field}.name", str)
        index = _get(item, "index", source, f"{field}.index", list)
        inputs = _get(item, "inputs", source, f"{field}.inputs", list)
        if len(index) != 2:
            _fail(source, f"{field}.index", f"must be [r, s]; got {index!r}")
        r, s = (_integer(v, source, f"{field}.index", 0, 2) for v in index)
        ins = tuple(_integer(v, source, f"{field}.inputs", 0, 2) for v in inputs)
        try:
            entry = Entry(name, (r, s), ins)
        except ValueError as exc:
            _fail(source, field, str(exc))
        if name in names:
            _fail(source, f"{field}.name", f"duplicate entry {name!r}")
        if (r, s) in indices:
            _fail(source, f"{field}.index", f"duplicate entry for D[{r}][{s}]")
        names.add(name)
        indices.add((r, s))
        entries.append(entry)
    return entries


def parse_document(d: Any, source: str, format_name: str) -> dict[str, Any]:
    """The validated constructor arguments of a model document.

    Args:
        d: the parsed JSON.
        source: names the document in messages (a file path).
        format_name: the required ``format`` field.

    Returns:
        ``entries``, ``memberships``, ``ranges`` (3 pairs), ``breakpoints`` (lists),
        ``consequents`` (list) and ``provenance`` (dict).

    Raises:
        ModelError: the first bad field, named.
    """
    if not isinstance(d, dict) or d.get("format") != format_name:
        got = d.get("format") if isinstance(d, dict) else type(d).__name__
        raise ModelError(f"{source}: not a {format_name} document (format={got!r})")
    structure = _get(d, "structure", source, "structure", dict)
    raw_memberships = structure.get("memberships")
    if raw_memberships is None:
        _fail(source, "structure.memberships", "is missing")
    coordinates = structure.get("coordinates", list(COORDINATES))
    if coordinates != list(COORDINATES):
        _fail(source, "structure.coordinates", f"must be {list(COORDINATES)}; got {coordinates!r}")
    entries = _entries(structure, source)
    n_parts = sum(len(e.inputs) for e in entries)
    if isinstance(raw_memberships, list):
        if len(raw_memberships) != n_parts:
            _fail(
                source,
                "structure.memberships",
                f"must hold one count per partition ({n_parts}); got {len(raw_memberships)}",
            )
        structure_ks = [
            _integer(k, source, f"structure.memberships[{p}]", 2, 64)
            for p, k in enumerate(raw_memberships)
        ]
        memberships: int | list[int] = structure_ks
    else:
        memberships = _integer(raw_memberships, source, "structure.memberships", 2, 64)
        structure_ks = [memberships] * n_parts

    ranges = _get(d, "normalisation_ranges", source, "normalisation_ranges", list)
    if len(ranges) != 3:
        _fail(source, "normalisation_ranges", f"must hold 3 [lo, hi] pairs; got {len(ranges)}")
    pairs = []
    for k, pair in enumerate(ranges):
        field = f"normalisation_ranges[{k}] ({COORDINATES[k]})"
        lo_hi = _numbers(pair, source, field)
        if len(lo_hi) != 2:
            _fail(source, field, f"must be [lo, hi]; got {pair!r}")
        if any(abs(v) > MAX_ANGLE for v in lo_hi):
            _fail(source, field, f"must lie in [-{MAX_ANGLE:g}, {MAX_ANGLE:g}] rad; got {pair!r}")
        used = any(k in e.inputs for e in entries)
        if used and not lo_hi[0] < lo_hi[1]:
            _fail(source, field, f"must have lo < hi; got [{lo_hi[0]}, {lo_hi[1]}]")
        if used and not lo_hi[1] - lo_hi[0] >= MIN_RANGE_WIDTH:
            _fail(
                source,
                field,
                f"must be at least {MIN_RANGE_WIDTH:g} rad wide; got [{lo_hi[0]}, {lo_hi[1]}]",
            )
        pairs.append(lo_hi)

    bps = _get(d, "breakpoints", source, "breakpoints", list)
    if len(bps) != n_parts:
        _fail(source, "breakpoints", f"must hold {n_parts} lists (one per input); got {len(bps)}")
    breakpoints = []
    for k, b in enumerate(bps):
        field = f"breakpoints[{k}]"
        values = _numbers(b, source, field)
        if len(values) != structure_ks[k] - 2:
            _fail(source, field, f"must hold {structure_ks[k] - 2} values; got {len(values)}")
        if any(not 0.0 <= v <= 1.0 for v in values):
            _fail(source, field, f"must lie in [0, 1]; got {values}")
        if any(b1 < b0 for b0, b1 in zip(values, values[1:], strict=False)):
            _fail(source, field, f"must be non-decreasing; got {values}")
        breakpoints.append(values)

    consequents = _numbers(
        _get(d, "consequents", source, "consequents", list), source, "consequents"
    )
    family, consequent_order = _model_class(structure, source)
    shapes = entry_shapes(entries, [family.n_memberships(k) for k in structure_ks])
    n_linear = sum(
        e.n_linear(shape, consequent_order) for e, shape in zip(entries, shapes, strict=True)
    )
    if len(consequents) != n_linear:
        _fail(source, "consequents", f"must hold {n_linear} values; got {len(consequents)}")
    big = [k for k, c in enumerate(consequents) if abs(c) > MAX_CONSEQUENT]
    if big:
        _fail(
            source,
            f"consequents[{big[0]}]",
            f"|{consequents[big[0]]:g}| exceeds {MAX_CONSEQUENT:g}; not a physical model",
        )
    provenance = d.get("provenance", {})
    if not isinstance(provenance, dict):
        _fail(source, "provenance", f"must be a JSON object; got {type(provenance).__name__}")
    return {
        "entries": entries,
        "memberships": memberships,
        "ranges": pairs,
        "breakpoints": breakpoints,
        "consequents": consequents,
        "provenance": provenance,
        "family": family,
        "consequent_order": consequent_order,
    }


def _model_class(structure: dict, source: str) -> tuple[MembershipFamily, int]:
    """``structure.family`` and ``structure.consequent_order``; files written before the
    membership families have neither and are the paper's (Zadeh, local linear)."""
    try:
        family = parse_family(structure.get("family", "zadeh"))
    except ValueError as exc:
        _fail(source, "structure.family", str(exc))
    order = structure.get("consequent_order", 1)
    if isinstance(order, bool) or order not in (0, 1):
        _fail(source, "structure.consequent_order", f"must be 0 or 1; got {order!r}")
    return family, int(order)
