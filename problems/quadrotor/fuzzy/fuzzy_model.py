"""An identified quadrotor model: the fuzzy inertia matrix D(q) (Nemes 2016, eqs. 22-23).

:class:`FuzzyInertiaModel` holds the TSK systems of the unknown entries with their breakpoints
and consequents; it evaluates D(q), its gradient and the inverse dynamics (by the same
Euler-Lagrange code as the ground truth, :func:`problems.quadrotor.physics.model.euler_lagrange_torques`),
and is saved and loaded as JSON. It is fitted by
:mod:`problems.quadrotor.final_model`, which this module does not import.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from evo.atomic import atomic_write
from problems.quadrotor.fuzzy.families import ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.model_document import ModelError, parse_document, read_document
from problems.quadrotor.fuzzy.partitions import knots
from problems.quadrotor.fuzzy.regression import (
    COORDINATES,
    Entry,
    check_consequent_order,
    check_structure,
    compact_structure,
    entry_shapes,
    partition_names,
)
from problems.quadrotor.fuzzy.tsk import TSKSystem
from problems.quadrotor.physics.model import as_states, euler_lagrange_torques, motion_states

__all__ = ["FuzzyInertiaModel", "ModelError", "load_model"]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    return value


#: :meth:`FuzzyInertiaModel.steep_transitions`' default threshold: 1 % of a partition's range.
STEEP_WIDTH = 0.01


class FuzzyInertiaModel:
    """An identified inertia matrix: TSK systems for the unknown entries (eq. 22-23).

    Args:
        entries: the structure.
        memberships: K, or one K per partition (the entries' inputs in order).
        ranges: ``(3, 2)`` normalisation ranges ``[lo, hi]`` per coordinate.
        breakpoints: one ``(K_p - 2,)`` array per partition (order of the entries' inputs).
        consequents: ``(n_linear,)`` in the column order of the regression matrix.
        provenance: free JSON-able metadata (data file, seed, objectives, genes ...).
        family: the membership family of every partition (default the paper's Zadeh).
        consequent_order: 1 (local linear consequents, the paper's) or 0 (constants).
    """

    FORMAT = "fuzzygenetic.FuzzyInertiaModel/1"

    def __init__(
        self,
        entries: Sequence[Entry],
        memberships: int | Sequence[int],
        ranges: np.ndarray,
        breakpoints: Sequence[np.ndarray],
        consequents: np.ndarray,
        provenance: dict | None = None,
        family: MembershipFamily | str = ZADEH,
        consequent_order: int = 1,
    ) -> None:
        self.family = parse_family(family)
        self.consequent_order = check_consequent_order(consequent_order)
        self.entries = tuple(entries)
        names = partition_names(self.entries)
        #: memberships per partition; ``memberships`` is its compact form (one K, or the tuple)
        self.structure = check_structure(memberships, names)
        self.memberships = compact_structure(self.structure)
        self.ranges = np.asarray(ranges, dtype=np.float64)
        if self.ranges.shape != (3, 2):
            raise ValueError(f"ranges must have shape (3, 2); got {self.ranges.shape}")
        n_parts = sum(len(e.inputs) for e in self.entries)
        if len(breakpoints) != n_parts:
            raise ValueError(f"breakpoints must hold {n_parts} arrays; got {len(breakpoints)}")
        self.breakpoints = [knots(b)[1:-1] for b in breakpoints]
        for name, k, b in zip(names, self.structure, self.breakpoints, strict=True):
            if b.shape != (k - 2,):
                raise ValueError(
                    f"the breakpoints of {name} must have shape ({k - 2},); got {b.shape}"
                )
        c = np.asarray(consequents, dtype=np.float64)
        #: per entry, the memberships of each input (the family's count per structure count)
        self.entry_structure: dict[str, tuple[int, ...]] = dict(
            zip(
                self.entry_names,
                entry_shapes(self.entries, [self.family.n_memberships(k) for k in self.structure]),
                strict=True,
            )
        )
        order = self.consequent_order
        sizes = [e.n_linear(self.entry_structure[e.name], order) for e in self.entries]
        if c.shape != (sum(sizes),):
            raise ValueError(f"consequents must have shape ({sum(sizes)},); got {c.shape}")
        self.consequents = c
        self.provenance = dict(provenance or {})
        self._systems: dict[str, TSKSystem | float] = {}
        off, p = 0, 0
        for e, n in zip(self.entries, sizes, strict=True):
            ce = c[off : off + n]
            off += n
            if not e.inputs:
                self._systems[e.name] = float(ce[0])
            else:
                d = len(e.inputs)
                self._systems[e.name] = TSKSystem(
                    self.breakpoints[p : p + d], ce, self.family, self.consequent_order
                )
                p += d

    @property
    def entry_names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.entries)

    @property
    def n_linear(self) -> int:
        """Number of consequent parameters."""
        return int(self.consequents.shape[0])

    def structure_summary(self) -> dict[str, dict[str, Any]]:
        """Per entry: its inputs, the memberships of each and its number of consequents."""
        out = {}
        for e in self.entries:
            ks = self.entry_structure[e.name]
            out[e.name] = {
                "inputs": [COORDINATES[m] for m in e.inputs],
                "memberships": list(ks),
                "n_linear": e.n_linear(ks, self.consequent_order),
            }
        return out

    def steep_transitions(
        self, min_width: float = STEEP_WIDTH, q: np.ndarray | None = None
    ) -> list[dict[str, Any]]:
        """The membership transitions narrower than ``min_width`` of their partition's range.

        Across an interval of normalised width ``w`` between neighbouring knots the memberships
        change by 1, with slopes up to ``2 / w``; ``dD/dq`` and so the Coriolis and centripetal
        torques follow. A transition narrower than the spacing of the training samples is not
        constrained by them (the cross-validation cannot see it) and makes the model's torques
        spike where a later flight crosses it. A zero width is a step of D(q).

        Args:
            min_width: the threshold, a fraction of the normalisation range (default 1 %).
            q: ``(N, 3)`` training attitudes, to count the samples inside each interval.

        Returns:
            One record per narrow interval: ``partition`` (e.g. ``"D23(phi)"``), ``lo`` and
            ``hi`` [rad], ``width`` (fraction of the range) and, with ``q``, ``samples``.
        """
        names = partition_names(self.entries)
        inputs = [m for e in self.entries for m in e.inputs]
        out = []
        for name, m, b in zip(names, inputs, self.breakpoints, strict=True):
            k = knots(b)
            lo_r, hi_r = self.ranges[m]
            if q is not None:  # in the normalised coordinate, as the memberships see it
                x = (np.asarray(q, dtype=np.float64)[:, m] - lo_r) / (hi_r - lo_r)
            for a, z in zip(k[:-1], k[1:], strict=True):
                if z - a >= min_width:
                    continue
                rec = {
                    "partition": name,
                    "lo": float(lo_r + a * (hi_r - lo_r)),
                    "hi": float(lo_r + z * (hi_r - lo_r)),
                    "width": float(z - a),
                }
                if q is not None:
                    rec["samples"] = int(np.count_nonzero((x >= a) & (x <= z)))
                out.append(rec)
        return out

    def _normalise(self, q: np.ndarray, inputs: tuple[int, ...]) -> np.ndarray:
        idx = list(inputs)
        return (q[:, idx] - self.ranges[idx, 0]) / (self.ranges[idx, 1] - self.ranges[idx, 0])

    def entry(self, name: str, q: np.ndarray) -> np.ndarray:
        """Values of entry ``name`` (e.g. ``"D23"``) at ``q`` ``(N, 3)``, shape ``(N,)``."""
        e = self._entry(name)
        q = as_states(q, "q")
        sys = self._systems[name]
        if not e.inputs:
            return np.full(q.shape[0], sys)
        return sys(self._normalise(q, e.inputs))

    def _entry(self, name: str) -> Entry:
        for e in self.entries:
            if e.name == name:
                return e
        raise ValueError(f"unknown entry {name!r}; the model has {', '.join(self.entry_names)}")

    def entry_values(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Every identified entry at ``q`` ``(N, 3)``: name -> ``(N,)`` values (for comparison
        with the truth, e.g. :func:`problems.quadrotor.physics.model.inertia_matrix`)."""
        return {e.name: self.entry(e.name, q) for e in self.entries}

    def entry_gradient(self, name: str, q: np.ndarray) -> np.ndarray:
        """dD/dq of entry ``name``, shape ``(N, 3)`` (chain rule through the normalisation)."""
        e = self._entry(name)
        q = as_states(q, "q")
        out = np.zeros((q.shape[0], 3))
        if e.inputs:
            g = self._systems[name].gradient(self._normalise(q, e.inputs))
            idx = list(e.inputs)
            out[:, idx] = g / (self.ranges[idx, 1] - self.ranges[idx, 0])
        return out

    def inertia_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), shape ``(N, 3, 3)``, symmetric; entries not in the structure are zero."""
        q = as_states(q, "q")
        D = np.zeros((q.shape[0], 3, 3))
        for e in self.entries:
            r, s = e.index
            v = self.entry(e.name, q)
            D[:, r, s] = v
            D[:, s, r] = v
        return D

    def inertia_matrix_gradient(self, q: np.ndarray) -> np.ndarray:
        """dD_ij/dq_k, shape ``(N, 3, 3, 3)`` indexed ``[n, i, j, k]``."""
        q = as_states(q, "q")
        dD = np.zeros((q.shape[0], 3, 3, 3))
        for e in self.entries:
            r, s = e.index
            g = self.entry_gradient(e.name, q)
            dD[:, r, s, :] = g
            dD[:, s, r, :] = g
        return dD

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Inverse dynamics with the identified D (eq. 3), shape ``(N, 3)``, as for the truth."""
        q, dq, ddq = motion_states(q, dq, ddq)
        return euler_lagrange_torques(
            self.inertia_matrix(q), self.inertia_matrix_gradient(q), dq, ddq
        )

    # ---- persistence ---------------------------------------------------------------------

    def to_dict(self) -> dict:
        """A JSON-able description (see :meth:`save`)."""
        return {
            "format": self.FORMAT,
            "structure": {
                "memberships": _jsonable(self.memberships),
                "family": self.family.spec,
                "consequent_order": self.consequent_order,
                "coordinates": list(COORDINATES),
                "entries": [
                    {"name": e.name, "index": list(e.index), "inputs": list(e.inputs)}
                    for e in self.entries
                ],
            },
            "normalisation_ranges": self.ranges.tolist(),
            "breakpoints": [b.tolist() for b in self.breakpoints],
            "consequents": self.consequents.tolist(),
            "provenance": _jsonable(self.provenance),
        }

    @classmethod
    def from_regression(
        cls,
        regression: Any,
        breakpoints: Sequence[np.ndarray],
        consequents: np.ndarray,
        provenance: dict | None = None,
    ) -> FuzzyInertiaModel:
        """The model of a :class:`~problems.quadrotor.fuzzy.regression.TorqueRegression`'s
        structure and model class (entries, memberships, ranges, family, consequent order)
        with these breakpoints and consequents."""
        return cls(
            regression.entries,
            regression.structure,
            regression.ranges,
            breakpoints,
            consequents,
            provenance,
            family=regression.family,
            consequent_order=regression.consequent_order,
        )

    @classmethod
    def from_dict(cls, d: dict, source: str = "model") -> FuzzyInertiaModel:
        """Inverse of :meth:`to_dict`, validated (:mod:`problems.quadrotor.fuzzy.model_document`).

        Raises:
            ModelError: a missing or bad field, named (a subclass of ValueError).
        """
        fields = parse_document(d, source, cls.FORMAT)
        try:
            return cls(**fields)
        except ValueError as exc:  # a combination the field checks do not cover
            raise ModelError(f"{source}: {exc}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as JSON, atomically (temporary file, then rename)."""
        text = json.dumps(self.to_dict(), indent=1)
        return atomic_write(path, lambda fh: fh.write(text.encode()))

    @classmethod
    def load(cls, path: str | os.PathLike) -> FuzzyInertiaModel:
        """Read a model written by :meth:`save`.

        Raises:
            ModelError: the file cannot be read, is not UTF-8 JSON, or is not a valid model
                (the message names the file and the field).
        """
        return cls.from_dict(read_document(path), source=str(Path(path)))


def load_model(path: str | os.PathLike) -> FuzzyInertiaModel:
    """Load a :class:`FuzzyInertiaModel` from JSON (validated; :class:`ModelError` if bad)."""
    return FuzzyInertiaModel.load(path)
