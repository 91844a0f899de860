"""The scalar score the sweep minimises and the ablation reports, against analytic values."""

from __future__ import annotations

import numpy as np
import pytest

from experiments._problems import problem_spec


def score(name, problem, front):
    return problem_spec(name).score(problem, front)


def make_problem(name):
    return problem_spec(name).build()


def _hv_2d(front: np.ndarray, ref: np.ndarray) -> float:
    """Brute-force 2-D hypervolume: the union of boxes, by a sweep over sorted f1."""
    pts = front[np.all(front < ref, axis=1)]
    pts = pts[np.argsort(pts[:, 0])]
    hv, best_f2 = 0.0, ref[1]
    for (f1, f2), nxt in zip(pts, list(pts[1:, 0]) + [ref[0]], strict=True):
        best_f2 = min(best_f2, f2)
        hv += (nxt - f1) * (ref[1] - best_f2)
    return hv


def test_zdt1_score_is_one_minus_the_hypervolume_ratio():
    problem = make_problem("zdt1")
    ref = np.asarray(problem.reference_point, dtype=float)
    true_hv = ref[0] * ref[1] - 1.0 / 3.0  # area under f2 = 1 - sqrt(f1) is 2/3, over [0, 1]
    f1 = np.linspace(0, 1, 21)
    front = np.column_stack([f1, 1 - np.sqrt(f1) + 0.3])  # a front 0.3 above the true one
    expected = 1 - _hv_2d(front, ref) / true_hv
    assert 0.1 < expected < 0.9
    assert score("zdt1", problem, front) == pytest.approx(expected, abs=2e-3)


def test_a_better_front_scores_lower_and_the_true_front_scores_about_zero():
    problem = make_problem("zdt1")
    f1 = np.linspace(0, 1, 400)
    true = np.column_stack([f1, 1 - np.sqrt(f1)])
    worse = true + [0.0, 0.5]
    assert score("zdt1", problem, true) == pytest.approx(0.0, abs=5e-3)
    assert score("zdt1", problem, true) < score("zdt1", problem, true + [0.0, 0.1])
    assert score("zdt1", problem, true + [0.0, 0.1]) < score("zdt1", problem, worse)


def test_a_front_dominating_nothing_scores_one_and_the_quadrotor_score_is_log10_mse():
    problem = make_problem("zdt1")
    far = np.asarray(problem.reference_point, dtype=float)[None, :] + 1.0
    assert score("zdt1", problem, far) == pytest.approx(1.0)
    mse = np.array([[3e-9, 1.0], [1e-7, 0.5]])
    assert score("quadrotor", None, mse) == pytest.approx(np.log10(3e-9))
