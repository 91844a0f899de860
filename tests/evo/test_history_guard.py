"""The history's hypervolume never hands moocore a -inf objective (moocore 0.3.2 segfaults on it)."""

import numpy as np

from evo.history import hypervolume


def test_minus_inf_inside_the_box_gives_inf_without_crashing():
    pts = np.array([[0.2, 0.3, -np.inf], [0.5, 0.5, 0.5]])
    assert hypervolume(pts, np.ones(3)) == np.inf


def test_points_outside_the_box_do_not_count():
    pts = np.array([[0.5, 0.5, 0.5], [2.0, -np.inf, 0.1]])
    assert hypervolume(pts, np.ones(3)) == 0.5**3
