"""Tests for evo.ranking: every ranker against an O(N^2) brute force, linear ranking, errors.

The references below build the full pairwise comparison tensor ``(N, N, M)`` with broadcasting
(or loop over fronts) and share no code with :mod:`evo.ranking`. Rows with NaN are, by the
documented convention, worse than every finite row in every objective and equal to each other;
the references realise this by replacing such rows by ``+inf`` (inputs here are otherwise finite).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.stats import rankdata

from evo.ranking import (
    RANKERS,
    BlockRanker,
    Ranker,
    get_ranker,
    linear_ranking,
    non_dominated,
    rank,
    register_ranker,
)

# ----------------------------------------------------------------------------- references


def _nan_as_worst(f):
    f = np.array(f, dtype=float)
    f[np.isnan(f).any(axis=1)] = np.inf
    return f


def _dominates(f):
    """``d[j, i]`` is True when row j Pareto-dominates row i."""
    le = (f[:, None, :] <= f[None, :, :]).all(axis=2)
    lt = (f[:, None, :] < f[None, :, :]).any(axis=2)
    return le & lt


def ref_block(f):
    f = _nan_as_worst(f)
    return 1.0 + _dominates(f).sum(axis=0)


def ref_slice(f):
    f = _nan_as_worst(f)
    d = _dominates(f)
    out = np.zeros(f.shape[0])
    left = np.ones(f.shape[0], dtype=bool)
    front = 1
    while left.any():
        current = left & ~d[left].any(axis=0)
        out[current] = front
        left &= ~current
        front += 1
    return out


def ref_quantity(f):
    f = _nan_as_worst(f)
    better = (f[:, None, :] < f[None, :, :]).sum(axis=2)  # [i, j]: objectives where i beats j
    worse = (f[:, None, :] > f[None, :, :]).sum(axis=2)
    return -(better - worse).sum(axis=1).astype(float)


REFERENCES = {"block": ref_block, "slice": ref_slice, "quantity": ref_quantity}

# small value alphabet: many ties and duplicate rows; NaN marks failed evaluations
objective_sets = st.integers(1, 4).flatmap(
    lambda m: hnp.arrays(
        np.float64,
        st.tuples(st.integers(0, 40), st.just(m)),
        elements=st.sampled_from([0.0, 1.0, 2.0, 3.0, np.nan]),
    )
)


# ----------------------------------------------------------------------------- rankers


@pytest.mark.parametrize("method", sorted(REFERENCES))
@settings(max_examples=150, deadline=None)
@given(f=objective_sets)
def test_ranker_matches_brute_force_with_ties_duplicates_nan(method, f):
    got = rank(f, method)
    assert got.shape == (f.shape[0],) and got.dtype == np.float64
    np.testing.assert_array_equal(got, REFERENCES[method](f))


@settings(max_examples=60, deadline=None)
@given(f=objective_sets)
def test_block_bitset_chunking_matches_brute_force(f):
    # bitsets even for tiny N; the smallest memory bound forces one 64-column chunk at a time
    np.testing.assert_array_equal(BlockRanker(small_n=0)(f), ref_block(f))
    np.testing.assert_array_equal(BlockRanker(max_bytes=1024, small_n=0)(f), ref_block(f))


@pytest.mark.parametrize("method", sorted(REFERENCES))
@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_ranker_matches_brute_force_larger_continuous(method, m):
    rng = np.random.default_rng(100 + m)
    f = rng.random((300, m))
    f[rng.integers(0, 300, 40)] = f[rng.integers(0, 300, 40)]  # duplicate rows
    f[:, 0] = np.round(f[:, 0], 1)  # ties in one column
    f[rng.integers(0, 300, 7), rng.integers(0, m, 7)] = np.nan
    np.testing.assert_array_equal(rank(f, method), REFERENCES[method](f))
    if method == "block":
        for ranker in (
            BlockRanker(max_bytes=1024),
            BlockRanker(small_n=0),
            BlockRanker(small_n=300),
        ):
            np.testing.assert_array_equal(ranker(f), REFERENCES[method](f))


@pytest.mark.parametrize("method", ["block", "slice", "quantity", "weighted-sum"])
def test_nan_rows_rank_strictly_worst_and_tie(method):
    rng = np.random.default_rng(7)
    f = rng.random((50, 3))
    f[[3, 10, 11]] = np.nan
    f[20, 1] = np.nan
    r = rank(f, method)
    bad = np.isnan(f).any(axis=1)
    assert r[~bad].max() < r[bad].min()
    assert np.unique(r[bad]).size == 1


@pytest.mark.parametrize("method", ["block", "slice", "quantity", "weighted-sum"])
def test_ranks_are_permutation_equivariant(method):
    rng = np.random.default_rng(11)
    f = np.round(rng.random((80, 3)), 1)
    perm = rng.permutation(80)
    np.testing.assert_array_equal(rank(f, method)[perm], rank(f[perm], method))


def test_all_nan_and_empty_inputs():
    for method in ["block", "slice", "quantity", "weighted-sum"]:
        assert rank(np.empty((0, 2)), method).shape == (0,)
        r = rank(np.full((4, 2), np.nan), method)
        assert np.unique(r).size == 1


def test_quantity_known_values():
    # one objective, values 0 < 1 < 1 < 2: scores (#greater - #less) = 3, 0, 0, -3
    np.testing.assert_array_equal(rank(np.array([[0.0], [1.0], [1.0], [2.0]])), [-3, 0, 0, 3])
    # two objectives, a trade-off pair and a dominated point
    f = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]])
    np.testing.assert_array_equal(rank(f, "quantity"), [-2, -2, 4])
    np.testing.assert_array_equal(rank(f, "block"), [1, 1, 3])
    np.testing.assert_array_equal(rank(f, "slice"), [1, 1, 2])


def test_weighted_sum_values_and_nan():
    f = np.array([[1.0, 2.0], [3.0, 0.0], [np.nan, 0.0], [0.0, 0.0]])
    r = rank(f, "weighted-sum", weights=[2.0, 1.0])
    np.testing.assert_allclose(r[[0, 1, 3]], [4.0, 6.0, 0.0])
    assert r[2] > 6.0
    np.testing.assert_allclose(rank(f[[0, 1]], "weighted-sum"), [1.5, 1.5])


def test_non_dominated_matches_brute_force():
    rng = np.random.default_rng(3)
    f = np.round(rng.random((200, 3)), 1)
    f[5] = f[6]
    f[[1, 2]] = np.nan
    expected = ~_dominates(_nan_as_worst(f)).any(axis=0) & ~np.isnan(f).any(axis=1)
    np.testing.assert_array_equal(non_dominated(f), expected)
    np.testing.assert_array_equal(non_dominated(f), ref_slice(f) == 1)


def test_registry_and_protocol():
    assert {"block", "slice", "quantity", "weighted-sum"} <= set(RANKERS)
    for name in RANKERS:
        assert isinstance(get_ranker(name), Ranker)
    with pytest.raises(ValueError, match="already registered"):
        register_ranker("block")(lambda: None)


# ----------------------------------------------------------------------------- linear ranking


def ref_linear_ranking(ranks, sp):
    r = np.where(np.isnan(ranks), np.nanmax(np.append(ranks, 0.0)) + 1.0, ranks)
    pos = rankdata(-r, method="average")  # worst gets position 1, ties share the mean position
    n = len(r)
    return 2.0 - sp + 2.0 * (sp - 1.0) * (pos - 1.0) / (n - 1.0)


@pytest.mark.parametrize("sp", [1.0, 1.2, 1.5, 2.0])
def test_linear_ranking_distinct_ranks(sp):
    rng = np.random.default_rng(5)
    ranks = rng.permutation(25).astype(float)
    fit = linear_ranking(ranks, sp)
    assert fit.sum() == pytest.approx(25.0, rel=1e-12)
    assert fit[np.argmin(ranks)] == pytest.approx(sp)
    assert fit[np.argmax(ranks)] == pytest.approx(2.0 - sp)
    # linear in position: equal steps of 2 (SP - 1) / (N - 1)
    steps = np.diff(fit[np.argsort(-ranks)])
    np.testing.assert_allclose(steps, 2 * (sp - 1) / 24, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    ranks=hnp.arrays(
        np.float64, st.integers(2, 30), elements=st.sampled_from([1.0, 2.0, 3.0, 7.5, np.nan])
    ),
    sp=st.floats(1.0, 2.0),
)
def test_linear_ranking_ties_share_the_mean(ranks, sp):
    fit = linear_ranking(ranks, sp)
    np.testing.assert_allclose(fit, ref_linear_ranking(ranks, sp), rtol=1e-12, atol=1e-12)
    assert fit.sum() == pytest.approx(len(ranks), rel=1e-12)
    assert fit.max() <= sp + 1e-12 and fit.min() >= 2 - sp - 1e-12


def test_linear_ranking_small_n():
    np.testing.assert_array_equal(linear_ranking(np.array([3.0]), 1.5), [1.0])
    assert linear_ranking(np.array([]), 1.5).shape == (0,)


# ----------------------------------------------------------------------------- bad input


def test_unknown_ranker_lists_valid_names():
    with pytest.raises(ValueError, match=r"unknown ranker 'pareto'.*'block'.*'quantity'.*'slice'"):
        rank(np.zeros((3, 2)), "pareto")


@pytest.mark.parametrize("sp", [0.9, 2.1, float("nan"), "1.5", True])
def test_pressure_outside_range(sp):
    with pytest.raises(ValueError, match=r"pressure must be a float in \[1, 2\]; got"):
        linear_ranking(np.arange(4.0), sp)


@pytest.mark.parametrize("method", ["block", "slice", "quantity", "weighted-sum"])
@pytest.mark.parametrize("shape", [(5,), (2, 3, 4), (4, 0)])
def test_wrong_objective_shapes(method, shape):
    with pytest.raises(
        ValueError, match=r"objectives must have shape \(n_individuals, n_objectives\).*got shape"
    ):
        rank(np.zeros(shape), method)


def test_bad_ranker_parameters():
    with pytest.raises(ValueError, match="weights must have one entry per objective"):
        rank(np.zeros((3, 2)), "weighted-sum", weights=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="weights must be a 1-D sequence"):
        get_ranker("weighted-sum", weights=[-1.0, 1.0])
    with pytest.raises(ValueError, match="bad parameters for ranker 'quantity'"):
        get_ranker("quantity", weights=[1.0])
    with pytest.raises(ValueError, match="max_bytes must be an integer >= 1024"):
        get_ranker("block", max_bytes=10)
    with pytest.raises(ValueError, match=r"small_n must be an integer in \[0, 4096\]; got -1"):
        get_ranker("block", small_n=-1)


def test_linear_ranking_wrong_shape():
    with pytest.raises(ValueError, match=r"ranks must have shape \(n_individuals,\)"):
        linear_ranking(np.zeros((3, 2)), 1.5)


def test_weighted_sum_undefined_sum_counts_as_failed():
    f = np.array([[np.inf, 0.0], [1.0, 1.0], [2.0, 0.5]])
    r = rank(f, "weighted-sum", weights=[0.0, 1.0])  # 0 * inf is undefined
    np.testing.assert_allclose(r[1:], [1.0, 0.5])
    assert r[0] > 1.0


@pytest.mark.parametrize("method", ["block", "slice", "quantity"])
@pytest.mark.parametrize("m", [2, 3, 4])
def test_infinite_objectives_rank_like_huge_finite_ones(method, m):
    # +-inf are ordinary (extreme) values; moocore itself crashes on -inf for M >= 3
    rng = np.random.default_rng(20 + m)
    f = np.round(rng.random((150, m)), 1)
    f[rng.random((150, m)) < 0.1] = np.inf
    f[rng.random((150, m)) < 0.1] = -np.inf
    np.testing.assert_array_equal(rank(f, method), REFERENCES[method](f))
    expected = ~_dominates(f).any(axis=0)
    np.testing.assert_array_equal(non_dominated(f), expected)


def test_non_numeric_objectives():
    with pytest.raises(ValueError, match="objectives must be a numeric array"):
        rank([["a", "b"]], "quantity")


@settings(max_examples=60, deadline=None)
@given(f=objective_sets, data=st.data())
def test_weighted_sum_matches_explicit_sum(f, data):
    m = f.shape[1]
    w = data.draw(st.lists(st.floats(0.0, 3.0), min_size=m, max_size=m))
    got = rank(f, "weighted-sum", weights=w)
    bad = np.isnan(f).any(axis=1)
    expected = np.array([sum(wk * v for wk, v in zip(w, row, strict=True)) for row in f[~bad]])
    np.testing.assert_allclose(got[~bad], expected, rtol=1e-12, atol=1e-12)
    if bad.any() and (~bad).any():
        assert got[bad].min() > got[~bad].max()
