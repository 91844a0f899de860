"""Tests for evo.operators: crossover children are parent segments, rates are right, errors."""

import inspect
from itertools import combinations

import numpy as np
import pytest
from scipy import stats

from evo.operators import (
    CROSSOVERS,
    MUTATIONS,
    Crossover,
    Mutation,
    acts_on,
    get_crossover,
    get_mutation,
    paper_mutation,
    per_bit_mutation,
    single_point_crossover,
    two_point_crossover,
    uniform_crossover,
)

#: the operators on chromosome bits (the others act on decoded genes: tests/evo/test_real_coded.py)
BIT_CROSSOVERS = {k: f for k, f in CROSSOVERS.items() if acts_on(f) == "bits"}
BIT_MUTATIONS = {k: f for k, f in MUTATIONS.items() if acts_on(f) == "bits"}


def _random_bits(rng, n, length, dtype=np.uint8):
    return rng.integers(0, 2, size=(n, length)).astype(dtype)


# ----------------------------------------------------------------------------- crossover


@pytest.mark.parametrize("name", ["single-point", "two-point", "uniform"])
@pytest.mark.parametrize("dtype", [np.uint8, bool])
def test_crossover_children_complement_each_other(name, dtype):
    rng = np.random.default_rng(1)
    parents = _random_bits(rng, 41, 30, dtype)
    before = parents.copy()
    kids = CROSSOVERS[name](parents, 0.9, rng)
    np.testing.assert_array_equal(parents, before)  # never in place
    assert kids.shape == parents.shape and kids.dtype == parents.dtype and kids is not parents
    a, b = parents[0:40:2], parents[1:40:2]
    c, d = kids[0:40:2], kids[1:40:2]
    # at every locus the pair's bits are the parents' bits, one each
    assert np.all(((c == a) & (d == b)) | ((c == b) & (d == a)))
    np.testing.assert_array_equal(kids[40], parents[40])  # odd last row copied


def _single_point_children(a, b):
    """All children pairs single-point crossover can make (pure Python, every cut)."""
    out = [(tuple(a), tuple(b))]
    for c in range(1, len(a)):
        out.append((tuple(a[:c]) + tuple(b[c:]), tuple(b[:c]) + tuple(a[c:])))
    return out


def _two_point_children(a, b):
    out = [(tuple(a), tuple(b))]
    for lo, hi in combinations(range(1, len(a)), 2):
        c = tuple(a[:lo]) + tuple(b[lo:hi]) + tuple(a[hi:])
        d = tuple(b[:lo]) + tuple(a[lo:hi]) + tuple(b[hi:])
        out.append((c, d))
    return out


@pytest.mark.parametrize(
    "func, reference",
    [(single_point_crossover, _single_point_children), (two_point_crossover, _two_point_children)],
)
def test_children_are_parent_segments(func, reference):
    rng = np.random.default_rng(2)
    parents = _random_bits(rng, 60, 12)
    kids = func(parents, 1.0, rng)
    for p in range(30):
        a, b = parents[2 * p].tolist(), parents[2 * p + 1].tolist()
        pair = (tuple(kids[2 * p].tolist()), tuple(kids[2 * p + 1].tolist()))
        assert pair in reference(a, b)


def test_single_point_cut_is_uniform():
    length, pairs = 8, 14000
    parents = np.zeros((2 * pairs, length), dtype=np.uint8)
    parents[1::2] = 1
    kids = single_point_crossover(parents, 1.0, np.random.default_rng(3))
    cuts = (kids[0::2] == 0).sum(axis=1)  # child A = zeros up to the cut, then ones
    assert cuts.min() >= 1 and cuts.max() <= length - 1
    obs = np.bincount(cuts, minlength=length)[1:]
    assert stats.chisquare(obs).pvalue > 1e-3


def test_two_point_segment_is_uniform_over_cut_pairs():
    length, pairs = 6, 20000
    parents = np.zeros((2 * pairs, length), dtype=np.uint8)
    parents[1::2] = 1
    kids = two_point_crossover(parents, 1.0, np.random.default_rng(4))
    ones = kids[0::2].astype(bool)  # child A holds B's ones exactly on [lo, hi)
    lo = np.argmax(ones, axis=1)
    hi = lo + ones.sum(axis=1)
    expected = np.zeros((2 * pairs // 2, length), dtype=bool)
    expected[:] = (np.arange(length) >= lo[:, None]) & (np.arange(length) < hi[:, None])
    np.testing.assert_array_equal(ones, expected)  # one contiguous segment
    assert lo.min() >= 1 and hi.max() <= length - 1 and np.all(hi > lo)
    codes = {pair: i for i, pair in enumerate(combinations(range(1, length), 2))}
    obs = np.bincount([codes[(int(x), int(y))] for x, y in zip(lo, hi, strict=True)])
    assert len(obs) == 10 and stats.chisquare(obs).pvalue > 1e-3


def test_uniform_crossover_swaps_each_locus_with_probability_half():
    pairs, length = 2000, 20
    parents = np.zeros((2 * pairs, length), dtype=np.uint8)
    parents[1::2] = 1
    kids = uniform_crossover(parents, 1.0, np.random.default_rng(5))
    swapped = kids[0::2].sum()
    assert stats.binomtest(int(swapped), pairs * length, 0.5).pvalue > 1e-3


@pytest.mark.parametrize("name", ["single-point", "two-point", "uniform"])
@pytest.mark.parametrize("rate", [0.0, 0.3, 0.8, 1.0])
def test_crossover_rate_per_pair(name, rate):
    pairs, length = 3000, 16
    parents = np.zeros((2 * pairs, length), dtype=np.uint8)
    parents[1::2] = 1
    kids = CROSSOVERS[name](parents, rate, np.random.default_rng(6))
    changed = (kids[0::2] != 0).any(axis=1)
    if rate in (0.0, 1.0) and name != "uniform":
        assert changed.mean() == rate
    else:
        # uniform crossover leaves a recombined pair unchanged with probability 2**-16: negligible
        assert stats.binomtest(int(changed.sum()), pairs, rate).pvalue > 1e-3


def test_crossover_short_chromosomes():
    rng = np.random.default_rng(7)
    one = np.array([[0], [1]], dtype=np.uint8)
    for f in BIT_CROSSOVERS.values():
        out = f(one, 1.0, rng)
        assert sorted(out[:, 0].tolist()) == [0, 1]
    two = np.array([[0, 0], [1, 1]], dtype=np.uint8)
    np.testing.assert_array_equal(single_point_crossover(two, 1.0, rng), [[0, 1], [1, 0]])
    np.testing.assert_array_equal(two_point_crossover(two, 1.0, rng), [[0, 1], [1, 0]])
    for f in BIT_CROSSOVERS.values():
        assert f(np.zeros((0, 5), dtype=np.uint8), 0.5, rng).shape == (0, 5)
        np.testing.assert_array_equal(f(two[:1], 1.0, rng), two[:1])


# ----------------------------------------------------------------------------- mutation


@pytest.mark.parametrize("dtype", [np.uint8, bool])
def test_paper_mutation_counts_are_stochastic_roundings(dtype):
    rng = np.random.default_rng(8)
    n, length = 25, 384  # 24 genes x 16 bits; 0.04 * 25 = 1 exactly, 0.01 * 384 = 3.84
    genomes = _random_bits(rng, n, length, dtype)
    before = genomes.copy()
    n_mut, bits = [], []
    for _ in range(2000):
        out = paper_mutation(genomes, rng, individual_rate=0.06, bit_rate=0.01)
        assert out.dtype == genomes.dtype and out.shape == genomes.shape
        flipped = out != genomes
        per_ind = flipped.sum(axis=1)
        n_mut.append((per_ind > 0).sum())
        bits.extend(per_ind[per_ind > 0].tolist())
    np.testing.assert_array_equal(genomes, before)
    n_mut, bits = np.array(n_mut), np.array(bits)
    # 0.06 * 25 = 1.5 -> 1 or 2 individuals, mean 1.5; 3.84 bits -> 3 or 4, mean 3.84
    assert set(np.unique(n_mut)) == {1, 2}
    assert stats.binomtest(int((n_mut == 2).sum()), len(n_mut), 0.5).pvalue > 1e-3
    assert set(np.unique(bits)) == {3, 4}
    assert stats.binomtest(int((bits == 4).sum()), len(bits), 0.84).pvalue > 1e-3


def test_paper_mutation_defaults_and_uniform_choice():
    rng = np.random.default_rng(9)
    genomes = np.zeros((25, 100), dtype=np.uint8)
    hits_ind = np.zeros(25)
    hits_bit = np.zeros(100)
    for _ in range(3000):
        out = paper_mutation(genomes, rng)  # 0.04 * 25 = 1 individual, 0.01 * 100 = 1 bit
        assert out.sum() == 1
        i, j = np.argwhere(out)[0]
        hits_ind[i] += 1
        hits_bit[j] += 1
    assert stats.chisquare(hits_ind).pvalue > 1e-3
    assert stats.chisquare(hits_bit).pvalue > 1e-3


def test_paper_mutation_flips_at_least_one_bit():
    rng = np.random.default_rng(10)
    genomes = np.zeros((10, 50), dtype=bool)
    out = paper_mutation(genomes, rng, individual_rate=1.0, bit_rate=0.0)
    np.testing.assert_array_equal(out.sum(axis=1), np.ones(10))
    out = paper_mutation(genomes, rng, individual_rate=1.0, bit_rate=1.0)
    assert out.all()
    np.testing.assert_array_equal(paper_mutation(genomes, rng, individual_rate=0.0), genomes)


@pytest.mark.parametrize("rate", [None, 0.05, 0.5])
def test_per_bit_mutation_rate(rate):
    rng = np.random.default_rng(11)
    genomes = _random_bits(rng, 200, 64)
    out = per_bit_mutation(genomes, rng, rate=rate)
    p = 1 / 64 if rate is None else rate
    flips = int((out != genomes).sum())
    assert stats.binomtest(flips, genomes.size, p).pvalue > 1e-3
    assert out.dtype == genomes.dtype
    assert per_bit_mutation(genomes, rng, rate=0.0).tolist() == genomes.tolist()
    np.testing.assert_array_equal(per_bit_mutation(genomes, rng, rate=1.0), 1 - genomes)


def test_same_seed_same_result():
    genomes = _random_bits(np.random.default_rng(0), 20, 48)
    for f in BIT_CROSSOVERS.values():
        a = f(genomes, 0.7, np.random.default_rng(5))
        np.testing.assert_array_equal(a, f(genomes, 0.7, np.random.default_rng(5)))
    for f in BIT_MUTATIONS.values():
        a = f(genomes, np.random.default_rng(5))
        np.testing.assert_array_equal(a, f(genomes, np.random.default_rng(5)))


def test_registries_and_signatures():
    assert set(CROSSOVERS) == {"single-point", "two-point", "uniform", "sbx"}
    assert set(MUTATIONS) == {"paper", "per-bit", "polynomial"}
    assert set(BIT_CROSSOVERS) == {"single-point", "two-point", "uniform"}
    assert set(BIT_MUTATIONS) == {"paper", "per-bit"}
    for f in BIT_CROSSOVERS.values():
        assert isinstance(f, Crossover)
        assert list(inspect.signature(f).parameters)[:3] == ["parents", "rate", "rng"]
    for f in BIT_MUTATIONS.values():
        assert isinstance(f, Mutation)
        assert list(inspect.signature(f).parameters)[:2] == ["genomes", "rng"]
    assert get_crossover("two-point") is two_point_crossover
    assert get_mutation("per-bit") is per_bit_mutation
    with pytest.raises(
        ValueError, match=r"unknown crossover 'xyz'; valid crossovers are 'sbx', 'single-point'"
    ):
        get_crossover("xyz")
    with pytest.raises(
        ValueError, match=r"unknown mutation 'xyz'; valid mutations are 'paper', 'per-bit', 'polyno"
    ):
        get_mutation("xyz")


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("name", ["single-point", "two-point", "uniform"])
def test_crossover_bad_inputs(name):
    f = CROSSOVERS[name]
    rng = np.random.default_rng(0)
    ok = np.zeros((4, 8), dtype=np.uint8)
    with pytest.raises(
        ValueError, match=r"parents must have shape \(n_individuals, n_bits\); got shape \(8,\)"
    ):
        f(ok[0], 0.5, rng)
    with pytest.raises(
        ValueError, match=r"parents must hold only 0/1 bits; got values in \[0, 2\]"
    ):
        f(ok + np.eye(4, 8, dtype=np.uint8) * 2, 0.5, rng)
    with pytest.raises(
        ValueError, match="parents must be a bool or 0/1 integer array; got dtype float64"
    ):
        f(ok.astype(float), 0.5, rng)
    for bad in (-0.1, 1.5, float("nan"), "0.5", None):
        with pytest.raises(ValueError, match=r"rate must be a float in \[0, 1\]; got"):
            f(ok, bad, rng)
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator; got int"):
        f(ok, 0.5, 3)


def test_mutation_bad_inputs():
    rng = np.random.default_rng(0)
    ok = np.zeros((4, 8), dtype=np.uint8)
    with pytest.raises(ValueError, match=r"individual_rate must be a float in \[0, 1\]; got 1.2"):
        paper_mutation(ok, rng, individual_rate=1.2)
    with pytest.raises(ValueError, match=r"bit_rate must be a float in \[0, 1\]; got -0.01"):
        paper_mutation(ok, rng, bit_rate=-0.01)
    with pytest.raises(ValueError, match=r"rate must be a float in \[0, 1\]; got 2"):
        per_bit_mutation(ok, rng, rate=2)
    for f in BIT_MUTATIONS.values():
        with pytest.raises(ValueError, match=r"genomes must have shape \(n_individuals, n_bits\)"):
            f(np.zeros((2, 3, 4), dtype=np.uint8), rng)
        with pytest.raises(
            ValueError, match="rng must be a numpy.random.Generator; got RandomState"
        ):
            f(ok, np.random.RandomState(0))
