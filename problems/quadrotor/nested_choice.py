"""The nested final choice of a GA against a deterministic reference, on training data only.

Both GA methods of the quadrotor identification (:mod:`problems.quadrotor.smooth_ga`, the GA
on the smooth class against the class search, and :mod:`problems.quadrotor.greybox_ga`, the
GA on the grey-box's correction against the deterministic grey-box) end the same way: the
training flight is split once (:data:`NESTED_SPLIT`) into an *inner* part, the only data the
GA and the reference are fitted and scored on, and an *outer* part of time blocks spread over
the flight that neither saw. The GA front's best member (lowest first objective) and the
reference, both fitted on the inner part, are compared by their torque MSE on the outer part
(:func:`pick_nested`); the winner then delivers its result on the whole training set. The
test window is never read.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from problems.quadrotor.final_model import NoUsableModel, front_best
from problems.quadrotor.scoring import HoldoutSplit

__all__ = ["NESTED_SPLIT", "NestedPick", "pick_nested", "split_nested"]

#: The nested hold-out: 2 of 10 time blocks spread over the flight, 0.25 s guard gaps.
NESTED_SPLIT = HoldoutSplit("blocks", fraction=0.2, blocks=10, guard=0.25)


def split_nested(train: Any, nested: HoldoutSplit) -> tuple[Any, Any]:
    """``(inner, outer)`` data-set tables of ``train`` by the single split ``nested``.

    Raises:
        ValueError: ``nested`` is not a single hold-out split, or a part is empty.
    """
    if not isinstance(nested, HoldoutSplit) or nested.cross_validation:
        raise ValueError(f"nested must be a single hold-out split; got {nested!r}")
    inner_idx, outer_idx = nested.indices(train["t"].to_numpy())
    return tuple(train.iloc[i].reset_index(drop=True) for i in (inner_idx, outer_idx))


@dataclass(frozen=True)
class NestedPick:
    """The outcome of :func:`pick_nested`.

    Attributes:
        row: the chosen GA front row, or -1 for the reference.
        reference_mse: the reference's outer-part torque MSE.
        ga_mse: the GA front best's (``inf`` if degenerate or unsupported), None without one.
        ga_row: the GA front best's row (None without one).
        unsupported: why the GA best's knots are not supported by the whole training set
            (``""``: they are).
    """

    row: int
    reference_mse: float
    ga_mse: float | None
    ga_row: int | None
    unsupported: str = ""

    @property
    def chosen(self) -> str:
        """``"ga"`` or ``"reference"``."""
        return "ga" if self.row >= 0 else "reference"

    @property
    def mse(self) -> float:
        """The chosen candidate's outer-part MSE."""
        return float(self.ga_mse) if self.row >= 0 else self.reference_mse


def pick_nested(
    front_genes: Any,
    front_objectives: Any,
    reference_mse: float,
    outer_mse: Callable[[np.ndarray], float],
    unsupported: Callable[[np.ndarray], str] | None = None,
) -> NestedPick:
    """The GA front's best or the reference, whichever predicts the outer part better (a tie
    keeps the reference).

    Args:
        front_genes: ``(n, n_genes)`` the GA front's genomes.
        front_objectives: ``(n, M)`` their objectives (the first is minimised).
        reference_mse: the reference's outer-part torque MSE.
        outer_mse: the outer-part torque MSE of a genome's model fitted on the inner part
            (may raise :class:`NoUsableModel`: the genome then scores ``inf``).
        unsupported: ``""`` or why a genome's knots are not supported by the whole training
            set (such a genome scores ``inf``); None: no check.
    """
    index = front_best(front_objectives)
    if index is None:
        return NestedPick(-1, float(reference_mse), None, None)
    genes = np.asarray(front_genes)[index]
    why = unsupported(genes) if unsupported is not None else ""
    try:
        ga_mse = math.inf if why else float(outer_mse(genes))
    except NoUsableModel:
        ga_mse = math.inf
    row = int(index) if ga_mse < reference_mse else -1
    return NestedPick(row, float(reference_mse), ga_mse, int(index), why)
