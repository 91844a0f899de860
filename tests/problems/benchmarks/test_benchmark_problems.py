"""Tests for problems.benchmarks: analytic objective values, fronts, hypervolumes, errors.

References are written independently of the implementation: per-individual pure-Python
formulas (``math``), brute-force enumeration of small genomes, and Riemann sums.
"""

import itertools
import math
import pickle

import numpy as np
import pytest

from evo.encoding import gray_decode, gray_encode
from evo.problem import EvaluationResult, Problem, check_result
from problems.benchmarks import DTLZ2, PROBLEMS, ZDT1, ZDT2, ZDT3, DeceptiveTrap, get_problem
from problems.benchmarks.deceptive import trap
from problems.benchmarks.zdt import ZDT3_FRONT_INTERVALS

# ----------------------------------------------------------------------------- references


def ref_zdt(x, kind):
    """ZDT1/2/3 for one decision vector, straight from Zitzler, Deb and Thiele (2000)."""
    n = len(x)
    f1 = x[0]
    g = 1 + 9 * sum(x[1:]) / (n - 1)
    if kind == 1:
        h = 1 - math.sqrt(f1 / g)
    elif kind == 2:
        h = 1 - (f1 / g) ** 2
    else:
        h = 1 - math.sqrt(f1 / g) - (f1 / g) * math.sin(10 * math.pi * f1)
    return [f1, g * h]


def ref_dtlz2(x, m):
    g = sum((xi - 0.5) ** 2 for xi in x[m - 1 :])
    out = []
    for j in range(1, m + 1):
        v = 1 + g
        for i in range(m - j):
            v *= math.cos(x[i] * math.pi / 2)
        if j > 1:
            v *= math.sin(x[m - j] * math.pi / 2)
        out.append(v)
    return out


# ----------------------------------------------------------------------------- protocol


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_problems_follow_the_protocol(name):
    p = get_problem(name)
    assert isinstance(p, Problem)
    rng = np.random.default_rng(0)
    genes = rng.integers(0, p.layout.max_value + 1, size=(17, p.layout.n_genes))
    res = p.evaluate(genes)
    assert isinstance(res, EvaluationResult)
    check_result(res, 17, p)
    assert res.genes is None and not res.failed.any()
    assert np.all(np.isfinite(res.objectives))
    assert p.reference_point.shape == (len(p.objective_names),)
    front = p.true_front(50)
    assert front.shape == (50, len(p.objective_names))
    # batch independence: rows do not depend on the rest of the batch
    np.testing.assert_array_equal(p.evaluate(genes[5:6]).objectives, res.objectives[5:6])
    # picklable and deterministic
    q = pickle.loads(pickle.dumps(p))
    np.testing.assert_array_equal(q.evaluate(genes).objectives, res.objectives)
    np.testing.assert_array_equal(q.reference_point, p.reference_point)


def test_defaults():
    for cls in (ZDT1, ZDT2, ZDT3):
        p = cls()
        assert (p.layout.n_genes, p.layout.bits) == (30, 16)
        np.testing.assert_array_equal(p.reference_point, [1.0, 1.0])
    d = DTLZ2()
    assert (d.layout.n_genes, d.layout.bits, d.n_objectives) == (12, 16, 3)
    t = DeceptiveTrap()
    assert (t.layout.n_genes, t.layout.bits) == (10, 5)


# ----------------------------------------------------------------------------- ZDT


@pytest.mark.parametrize("kind, cls", [(1, ZDT1), (2, ZDT2), (3, ZDT3)])
def test_zdt_matches_formula_at_random_points(kind, cls):
    p = cls(n_vars=7, bits=10)
    rng = np.random.default_rng(kind)
    genes = rng.integers(0, 1024, size=(40, 7))
    genes[0] = [1023, 1023, 0, 0, 0, 0, 0]
    got = p.evaluate(genes).objectives
    expected = [ref_zdt([v / 1023 for v in row], kind) for row in genes.tolist()]
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(p.decode(genes), genes / 1023)


def test_zdt_hand_computed_point():
    # x = (1, 1, 0): g = 1 + 9 * 1 / 2 = 5.5
    genes = np.array([[15, 15, 0]])
    np.testing.assert_allclose(
        ZDT1(n_vars=3, bits=4).evaluate(genes).objectives, [[1.0, 5.5 - math.sqrt(5.5)]]
    )
    np.testing.assert_allclose(
        ZDT2(n_vars=3, bits=4).evaluate(genes).objectives, [[1.0, 5.5 - 1 / 5.5]]
    )


@pytest.mark.parametrize(
    "cls, front",
    [
        (ZDT1, lambda f1: 1 - np.sqrt(f1)),
        (ZDT2, lambda f1: 1 - f1**2),
        (ZDT3, lambda f1: 1 - np.sqrt(f1) - f1 * np.sin(10 * np.pi * f1)),
    ],
)
def test_zdt_pareto_set_lies_on_the_front(cls, front):
    p = cls()
    genes = np.zeros((64, 30), dtype=np.int64)
    genes[:, 0] = np.linspace(0, 65535, 64).astype(np.int64)
    f = p.evaluate(genes).objectives
    np.testing.assert_allclose(f[:, 0], genes[:, 0] / 65535)
    np.testing.assert_allclose(f[:, 1], front(f[:, 0]), atol=1e-15)
    np.testing.assert_allclose(p.true_front(200)[:, 1], front(p.true_front(200)[:, 0]), atol=1e-15)


def test_zdt_hypervolume_of_true_front_is_analytic():
    # 2/3 and 1/3 for the reference (1, 1); n points lose at most ~1/n of it
    assert ZDT1().hypervolume(ZDT1().true_front(10_000)) == pytest.approx(2 / 3, abs=2e-4)
    assert ZDT2().hypervolume(ZDT2().true_front(10_000)) == pytest.approx(1 / 3, abs=2e-4)
    assert ZDT1().hypervolume(ZDT1().true_front(100)) < ZDT1().hypervolume(ZDT1().true_front(1000))


def test_zdt3_front_pieces_by_brute_force():
    f1 = np.linspace(0.0, 1.0, 2_000_001)
    f2 = 1 - np.sqrt(f1) - f1 * np.sin(10 * np.pi * f1)
    # on a monotone f1 grid, a point is non-dominated iff its f2 beats every earlier f2
    prior_min = np.minimum.accumulate(np.concatenate([[np.inf], f2[:-1]]))
    nd = f2 < prior_min
    starts = f1[np.flatnonzero(nd & ~np.concatenate([[False], nd[:-1]]))]
    ends = f1[np.flatnonzero(nd & ~np.concatenate([nd[1:], [False]]))]
    np.testing.assert_allclose(np.column_stack([starts, ends]), ZDT3_FRONT_INTERVALS, atol=2e-6)
    # hypervolume for (1, 1): integral of 1 - (best f2 so far) over f1, a Riemann sum
    best = np.minimum(np.minimum.accumulate(np.where(nd, f2, np.inf)), 1.0)
    hv = np.sum(1 - best[:-1]) * (f1[1] - f1[0])
    p = ZDT3()
    front = p.true_front(20_000)
    assert p.hypervolume(front) == pytest.approx(hv, rel=5e-4)
    # every sampled point is on a piece and non-dominated among the samples
    lo, hi = ZDT3_FRONT_INTERVALS.T
    assert np.all(((front[:, :1] >= lo - 1e-12) & (front[:, :1] <= hi + 1e-12)).any(axis=1))


# ----------------------------------------------------------------------------- DTLZ2


@pytest.mark.parametrize("m, n_vars", [(3, 12), (2, 5), (4, 8)])
def test_dtlz2_matches_formula(m, n_vars):
    p = DTLZ2(n_vars=n_vars, n_objectives=m, bits=8)
    rng = np.random.default_rng(m)
    genes = rng.integers(0, 256, size=(30, n_vars))
    expected = [ref_dtlz2([v / 255 for v in row], m) for row in genes.tolist()]
    np.testing.assert_allclose(p.evaluate(genes).objectives, expected, rtol=1e-12, atol=1e-15)


def test_dtlz2_known_points_and_front():
    p = DTLZ2()
    mid = 32767  # x = 0.49999237..., g = 10 * (0.5 / 65535)^2
    genes = np.full((3, 12), mid)
    genes[0, :2] = [0, 0]  # -> (1, 0, 0)
    genes[1, :2] = [0, 65535]  # -> (0, 1, 0)
    genes[2, :2] = [65535, 0]  # -> (0, 0, 1)
    f = p.evaluate(genes).objectives
    g = 10 * (0.5 / 65535) ** 2
    np.testing.assert_allclose(f, np.eye(3) * (1 + g), atol=1e-15)
    front = p.true_front(5000)
    np.testing.assert_allclose((front**2).sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(front >= 0)
    front4 = DTLZ2(n_vars=8, n_objectives=4).true_front(300)
    np.testing.assert_allclose((front4**2).sum(axis=1), 1.0, rtol=1e-12)


def test_dtlz2_hypervolume_approaches_analytic_value():
    p = DTLZ2()
    exact = 1 - math.pi / 6  # unit cube minus the unit ball's octant
    hvs = [p.hypervolume(p.true_front(n)) for n in (1000, 4000, 16000)]
    assert hvs[0] < hvs[1] < hvs[2] < exact
    assert hvs[2] == pytest.approx(exact, rel=0.01)
    p2 = DTLZ2(n_vars=5, n_objectives=2)
    assert p2.hypervolume(p2.true_front(20000)) == pytest.approx(1 - math.pi / 4, rel=1e-3)


# ----------------------------------------------------------------------------- deceptive


def test_trap_values():
    np.testing.assert_array_equal(trap(np.arange(6), 5), [4, 3, 2, 1, 0, 5])


def test_deceptive_unitation_counts_chromosome_bits():
    p = DeceptiveTrap(n_blocks=4, block_size=5)
    rng = np.random.default_rng(3)
    genes = rng.integers(0, 32, size=(50, 4))
    bits = gray_encode(genes, 5).reshape(50, 4, 5)
    np.testing.assert_array_equal(p.unitation(genes), bits.sum(axis=2))


def test_deceptive_objectives_hand_computed():
    p = DeceptiveTrap(n_blocks=3, block_size=4)
    blocks = np.array([[1, 1, 1, 1], [0, 0, 0, 0], [0, 1, 1, 0]], dtype=bool)  # u = 4, 0, 2
    genes = gray_decode(blocks.reshape(1, 12), 4)
    # trap: 4 + 3 + 1 = 8; inverse trap (u -> 4 - u = 0, 4, 2): 3 + 4 + 1 = 8; total 12
    np.testing.assert_allclose(p.evaluate(genes).objectives, [[1 - 8 / 12, 1 - 8 / 12]])


def test_deceptive_front_by_enumeration():
    p = DeceptiveTrap(n_blocks=3, block_size=3)
    genes = np.array(list(itertools.product(range(8), repeat=3)))
    f = p.evaluate(genes).objectives
    dominated = (
        (f[:, None, :] <= f[None, :, :]).all(axis=2) & (f[:, None, :] < f[None, :, :]).any(axis=2)
    ).any(axis=0)
    front = np.unique(f[~dominated], axis=0)
    np.testing.assert_allclose(front, np.unique(p.true_front(4), axis=0), atol=1e-15)
    # the optimal chromosomes have each block all ones or all zeros
    u = p.unitation(genes[~dominated])
    assert np.all((u == 0) | (u == 3))
    assert p.hypervolume(front) == pytest.approx(p.exact_hypervolume(), abs=1e-15)
    # 1 - a^2 B (B + 1) / 2 with a = 1/9, B = 3
    assert p.exact_hypervolume() == pytest.approx(1 - 6 / 81, abs=1e-15)


# ----------------------------------------------------------------------------- errors


def test_unknown_problem_lists_valid_names():
    with pytest.raises(ValueError, match=r"unknown problem 'zdt7'; valid problems are .*'zdt1'"):
        get_problem("zdt7")
    with pytest.raises(ValueError, match="bad parameters for problem 'zdt1'"):
        get_problem("zdt1", n_objectives=3)


def test_bad_construction_parameters():
    with pytest.raises(ValueError, match="ZDT1: n_vars must be an integer >= 2; got 1"):
        ZDT1(n_vars=1)
    with pytest.raises(ValueError, match=r"ZDT2: bits must be an integer in \[1, 62\]; got 0"):
        ZDT2(bits=0)
    with pytest.raises(ValueError, match="DTLZ2: n_vars must be an integer >= 3; got 2"):
        DTLZ2(n_vars=2)
    with pytest.raises(ValueError, match="DTLZ2: n_objectives must be an integer >= 2; got 1"):
        DTLZ2(n_objectives=1)
    with pytest.raises(ValueError, match="DeceptiveTrap: block_size must be an integer >= 2"):
        DeceptiveTrap(block_size=1)
    with pytest.raises(ValueError, match="ZDT3: reference_point must be 2 finite floats"):
        ZDT3(reference_point=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="DeceptiveTrap.exact_hypervolume is defined for"):
        DeceptiveTrap(reference_point=[2.0, 2.0]).exact_hypervolume()


def test_bad_genes_and_fronts():
    p = ZDT1(n_vars=4, bits=3)
    with pytest.raises(
        ValueError,
        match=r"ZDT1.evaluate: genes must have shape \(batch_size, 4\); got shape \(2, 3\)",
    ):
        p.evaluate(np.zeros((2, 3), dtype=int))
    with pytest.raises(ValueError, match=r"genes must lie in \[0, 7\]; got values in \[0, 8\]"):
        p.evaluate(np.array([[0, 0, 0, 8]]))
    with pytest.raises(ValueError, match="genes must be an integer array; got dtype float64"):
        p.evaluate(np.zeros((1, 4)))
    with pytest.raises(
        ValueError, match=r"ZDT1.hypervolume: front must have shape \(n_points, 2\)"
    ):
        p.hypervolume(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n must be an integer >= 1; got 0"):
        p.true_front(0)
    # NaN rows and points beyond the reference are ignored
    assert p.hypervolume(np.array([[0.5, 0.5], [np.nan, 0.0], [2.0, 0.0]])) == pytest.approx(0.25)
    assert p.hypervolume(np.empty((0, 2))) == 0.0


def test_hypervolume_with_infinite_objectives():
    d = DTLZ2()
    pts = np.array([[0.5, 0.5, 0.5], [np.inf, 0.0, 0.0], [0.9, 0.9, 2.0]])
    assert d.hypervolume(pts) == pytest.approx(0.125)
    assert d.hypervolume(np.array([[0.5, -np.inf, 0.5], [0.2, 0.2, 0.2]])) == np.inf
    assert d.hypervolume(np.array([[2.0, -np.inf, 0.5], [0.5, 0.5, 0.5]])) == pytest.approx(0.125)
