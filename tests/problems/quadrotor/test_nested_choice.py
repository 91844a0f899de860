"""The nested final choice both GA methods share (problems/quadrotor/nested_choice.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.quadrotor.final_model import NoUsableModel
from problems.quadrotor.nested_choice import pick_nested

FRONT = np.array([[1, 2], [3, 4], [5, 6]])
OBJ = np.array([[0.3, 1.0], [0.1, 2.0], [np.nan, 0.0]])  # row 1 is the front's best


def test_the_front_best_wins_only_when_it_predicts_the_outer_part_better():
    seen = []

    def outer(genes):
        seen.append(genes.tolist())
        return 0.5

    better = pick_nested(FRONT, OBJ, 0.6, outer)
    assert seen == [[3, 4]] and better.row == 1 and better.chosen == "ga" and better.mse == 0.5
    tie = pick_nested(FRONT, OBJ, 0.5, outer)  # a tie keeps the reference
    assert tie.row == -1 and tie.ga_row == 1 and tie.mse == 0.5
    empty = pick_nested(np.empty((0, 2)), np.empty((0, 2)), 0.6, outer)
    assert empty.row == -1 and empty.ga_mse is None and empty.mse == 0.6


def test_unsupported_or_degenerate_knots_lose():
    unsupported = pick_nested(FRONT, OBJ, 0.6, lambda g: 0.1, lambda g: "an empty interval")
    assert unsupported.row == -1 and math.isinf(unsupported.ga_mse)
    assert unsupported.unsupported == "an empty interval"

    def degenerate(genes):
        raise NoUsableModel("singular")

    assert math.isinf(pick_nested(FRONT, OBJ, 0.6, degenerate).ga_mse)


def test_only_a_single_split_nests():
    from problems.quadrotor.nested_choice import split_nested
    from problems.quadrotor.scoring import HoldoutSplit

    with pytest.raises(ValueError, match="single hold-out split"):
        split_nested(None, HoldoutSplit())
