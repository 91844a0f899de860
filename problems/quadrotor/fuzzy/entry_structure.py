"""Which coordinates each entry of D(q) depends on: the paper's structure or a chosen one.

With principal body axes and equal moments the paper's reasoning gives D11, D12 constant, D13
a function of theta and D22 of phi (:data:`~problems.quadrotor.fuzzy.regression.PAPER_ENTRIES`). A
full inertia tensor (products of inertia: an offset gimbal, a battery off the centre line)
makes J = W^T I W depend on more: J12 = I12 cos(phi) - I13 sin(phi) on phi, J13, J23 and J33
on phi and theta, only J11 stays constant (the project note, section 8). Nothing depends on psi.

An entry structure is a mapping entry name -> inputs (a subset of ``("phi", "theta")``); its
text form, as the command line takes it, is ``D11=,D12=phi,D13=phi+theta,...`` (every entry
named once; an empty right-hand side is a constant). :data:`FULL_ENTRIES` is every entry on
(phi, theta).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from problems.quadrotor.fuzzy.regression import COORDINATES, PAPER_ENTRIES, Entry

__all__ = [
    "ENTRY_INDEX",
    "FULL_ENTRIES",
    "entries_from_inputs",
    "parse_entries",
    "entries_spec",
]

#: The six entries of the symmetric D, in the column order of the regression.
ENTRY_INDEX: dict[str, tuple[int, int]] = {e.name: e.index for e in PAPER_ENTRIES}


def entries_from_inputs(inputs: Mapping[str, Sequence[str]]) -> tuple[Entry, ...]:
    """Entries from ``name -> input names``, in the order D11, D12, D13, D22, D23, D33.

    Raises:
        ValueError: an unknown entry or coordinate, psi as an input, or a missing entry.
    """
    unknown = set(inputs) - set(ENTRY_INDEX)
    if unknown:
        raise ValueError(
            f"unknown entries {sorted(unknown)}; the entries are {', '.join(ENTRY_INDEX)}"
        )
    missing = [n for n in ENTRY_INDEX if n not in inputs]
    if missing:
        raise ValueError(f"every entry must be given its inputs; missing {', '.join(missing)}")
    out = []
    for name, index in ENTRY_INDEX.items():
        coords = []
        for c in inputs[name]:
            if c not in COORDINATES[:2]:
                raise ValueError(
                    f"the inputs of {name} must be phi and/or theta (D does not depend on psi); "
                    f"got {c!r}"
                )
            coords.append(COORDINATES.index(c))
        out.append(Entry(name, index, tuple(sorted(set(coords)))))
    return tuple(out)


def parse_entries(text: str) -> tuple[Entry, ...]:
    """Entries from ``"D11=,D12=phi,D13=phi+theta,..."``, ``"paper"`` or ``"full"``."""
    if text == "paper":
        return PAPER_ENTRIES
    if text == "full":
        return FULL_ENTRIES
    inputs: dict[str, list[str]] = {}
    for item in text.split(","):
        name, sep, rhs = item.strip().partition("=")
        if not sep:
            raise ValueError(
                f"entry structure items must be NAME=INPUTS (e.g. D13=phi+theta); got {item!r}"
            )
        if name in inputs:
            raise ValueError(f"entry {name} is given twice")
        inputs[name] = [c for c in rhs.split("+") if c]
    return entries_from_inputs(inputs)


def entries_spec(entries: Sequence[Entry]) -> str:
    """The text form of :func:`parse_entries` (``"paper"`` or ``"full"`` where they match)."""
    entries = tuple(entries)
    if entries == PAPER_ENTRIES:
        return "paper"
    if entries == FULL_ENTRIES:
        return "full"
    return ",".join(f"{e.name}={'+'.join(COORDINATES[m] for m in e.inputs)}" for e in entries)


#: Every entry a function of (phi, theta): the structure of a full inertia tensor.
FULL_ENTRIES: tuple[Entry, ...] = tuple(
    Entry(name, index, (0, 1)) for name, index in ENTRY_INDEX.items()
)
