"""Tests for problems.benchmarks.fronts: the locally computed true fronts of the suite.

Independent checks: closed-form hypervolumes against moocore on dense samples, pymoo's own
fronts where pymoo computes them locally, the Pareto sets evaluated by pymoo (feasible, on the
front), and random feasible points of each problem, which must add (almost) nothing to the
front's hypervolume.
"""

import math
import warnings

import numpy as np
import pytest

from evo.diversity import das_dennis
from evo.history import hypervolume
from problems.benchmarks.fronts import (
    FRONTS,
    osy_pareto_set,
    reference_point,
    true_front,
    true_hypervolume,
)

pymoo_problems = pytest.importorskip("pymoo.problems")


def pymoo(name, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pymoo_problems.get_problem(name, **options)


def random_feasible_front(problem, n, rng, fix=None):
    """The non-dominated feasible objective vectors of ``n`` random points of ``problem``."""
    x = problem.xl + (problem.xu - problem.xl) * rng.random((n, problem.n_var))
    if fix is not None:
        x = fix(x)
    out = problem.evaluate(x, return_values_of=["F", "G"], return_as_dictionary=True)
    feasible = np.ones(n, dtype=bool) if out.get("G") is None else (out["G"] <= 0).all(axis=1)
    return out["F"][feasible]


def test_reference_point_is_nadir_plus_a_tenth_of_the_range():
    f = np.array([[0.0, 2.0], [1.0, -2.0]])
    np.testing.assert_allclose(reference_point(f), [1.1, 2.4])


@pytest.mark.parametrize("m", [2, 3])
def test_closed_form_hypervolumes_match_dense_samples(m):
    ref = np.full(m, 1.1)
    # a dense sample's hypervolume approaches the closed form from below
    h = {2: 4000, 3: 120}[m]
    sphere = das_dennis(h, m)
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    exact = true_hypervolume("dtlz2", m, ref, sphere)
    assert exact == pytest.approx(1.1**m - math.pi ** (m / 2) / math.gamma(m / 2 + 1) / 2**m)
    sampled = hypervolume(sphere, ref)
    assert sampled <= exact and sampled == pytest.approx(exact, rel=0.02)
    simplex = 0.5 * das_dennis(h, m)
    ref = np.full(m, 0.55)
    exact = true_hypervolume("dtlz1", m, ref, simplex)
    assert exact == pytest.approx(0.55**m - 0.5**m / math.factorial(m))
    assert hypervolume(simplex, ref) <= exact
    assert hypervolume(simplex, ref) == pytest.approx(exact, rel=0.02)


@pytest.mark.parametrize(
    ("name", "m"),
    [
        ("zdt1", 2),
        ("zdt2", 2),
        ("zdt3", 2),
        ("zdt6", 2),
        ("bnh", 2),
        ("dtlz1", 3),
        ("dtlz2", 3),
        ("c2dtlz2", 3),
        ("c3dtlz4", 3),
    ],
)
def test_fronts_agree_with_pymoos_local_ones(name, m):
    ours = true_front(name, m)
    options = {"n_obj": m} if m > 2 else {}
    theirs = pymoo(name, **options).pareto_front()
    ref = reference_point(ours)
    hv_ours = true_hypervolume(name, m, ref, ours)
    # pymoo's points add nothing beyond the sampling resolution, and ours are not better
    # than the front itself: pymoo's sample is within 1 % below (it is sparser)
    assert hypervolume(np.concatenate([ours, theirs]), ref) <= hv_ours * (1 + 2e-3)
    assert hypervolume(theirs, ref) <= hv_ours * (1 + 1e-9)
    assert hypervolume(theirs, ref) >= hv_ours * 0.88


def test_osy_pareto_set_is_feasible_and_gives_the_front():
    problem = pymoo("osy")
    x = osy_pareto_set(200)
    out = problem.evaluate(x, return_values_of=["F", "G"], return_as_dictionary=True)
    assert (out["G"] <= 1e-9).all()
    front = true_front("osy", 2)
    ref = reference_point(front)
    np.testing.assert_allclose(hypervolume(out["F"], ref), hypervolume(front, ref), rtol=2e-3)


@pytest.mark.parametrize(
    ("name", "m", "fix"),
    [
        ("osy", 2, None),
        ("tnk", 2, None),
        ("bnh", 2, None),
        ("zdt3", 2, lambda x: np.column_stack([x[:, :1], np.zeros((len(x), x.shape[1] - 1))])),
        ("dtlz7", 3, lambda x: np.column_stack([x[:, :2], np.zeros((len(x), x.shape[1] - 2))])),
    ],
)
def test_random_feasible_points_add_almost_nothing(name, m, fix):
    options = {"n_obj": m} if m > 2 else {}
    problem = pymoo(name, **options)
    front = true_front(name, m)
    sample = random_feasible_front(problem, 200_000, np.random.default_rng(0), fix)
    ref = reference_point(front)
    hv = hypervolume(front, ref)
    assert hypervolume(np.concatenate([front, sample]), ref) <= hv * (1 + 1e-3)


def test_tnk_front_lies_on_its_constraint_boundary():
    problem = pymoo("tnk")
    front = true_front("tnk", 2)  # TNK's objectives are x itself
    g = problem.evaluate(front, return_values_of=["G"])
    assert np.abs(g[:, 0]).max() < 1e-12 and (g[:, 1] <= 1e-12).all()


def test_every_problem_has_a_front_and_bad_requests_are_refused():
    for name in FRONTS:
        m = 3 if name.startswith(("dtlz", "c")) else 2
        f = true_front(name, m, resolution=300)
        assert f.shape[1] == m and len(f) >= 50 and np.isfinite(f).all()
    with pytest.raises(ValueError, match="no true front for 'zdt5'"):
        true_front("zdt5")
    with pytest.raises(ValueError, match="osy has 2 objectives; got n_obj=3"):
        true_front("osy", 3)
    with pytest.raises(ValueError, match="dtlz7 needs n_obj >= 3; got 2"):
        true_front("dtlz7", 2)
