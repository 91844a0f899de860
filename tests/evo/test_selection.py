"""Tests for evo.selection: SUS copy counts (exact and statistical), tournament, roulette, errors."""

import math

import numpy as np
import pytest
from scipy import stats

from evo.selection import (
    SELECTIONS,
    Selection,
    get_selection,
    roulette_selection,
    stochastic_universal_sampling,
    tournament_selection,
)


def _random_fitness(rng, n):
    f = rng.random(n) * rng.integers(1, 4, n)
    f[rng.random(n) < 0.2] = 0.0
    f[0] = 0.5  # positive sum
    return f


def test_sus_copies_are_floor_or_ceil_of_expected():
    rng = np.random.default_rng(0)
    for trial in range(300):
        n = int(rng.integers(1, 40))
        n_select = int(rng.integers(0, 60))
        f = _random_fitness(rng, n)
        idx = stochastic_universal_sampling(f, n_select, rng)
        assert idx.shape == (n_select,) and idx.dtype == np.int64
        counts = np.bincount(idx, minlength=n)
        expected = n_select * f / f.sum()
        lo = np.floor(expected + 1e-9 * (1 + expected))
        hi = np.ceil(expected - 1e-9 * (1 + expected))
        assert np.all((counts >= lo - 1e-9) & (counts <= hi + 1e-9)), trial
        assert np.all(counts[f == 0] == 0)


def test_sus_matches_pointer_loop_reference():
    # the same offset u as the implementation's first draw; pointers walked in pure Python
    f = np.array([0.3, 0.0, 1.2, 0.5, 2.0, 0.0, 0.9])
    for seed in range(50):
        u = np.random.default_rng(seed).random()
        n_select = 11
        step = f.sum() / n_select
        expected = []
        for k in range(n_select):
            p = (u + k) * step
            acc = 0.0
            for i, fi in enumerate(f):
                acc += fi
                if p < acc:
                    expected.append(i)
                    break
        got = stochastic_universal_sampling(f, n_select, np.random.default_rng(seed))
        np.testing.assert_array_equal(np.sort(got), expected)


def test_sus_ceil_frequency_is_the_fractional_part():
    # P(individual i gets ceil(e_i) copies) = frac(e_i) exactly: binomial test per individual
    f = np.array([1.0, 2.0, 3.5, 0.7, 4.1, 0.2, 2.5])
    n_select = 9
    e = n_select * f / f.sum()
    frac = e - np.floor(e)
    draws = 4000
    rng = np.random.default_rng(1234)
    counts = np.stack(
        [
            np.bincount(stochastic_universal_sampling(f, n_select, rng), minlength=7)
            for _ in range(draws)
        ]
    )
    ceil_hits = (counts == np.ceil(e)).sum(axis=0)
    for i in range(7):
        p = stats.binomtest(int(ceil_hits[i]), draws, frac[i]).pvalue
        assert p > 1e-3 / 7, (i, ceil_hits[i] / draws, frac[i])
    # chi-square of the total copies against draws * e_i (conservative: SUS is less variable
    # than the multinomial the test assumes, so a bias is what would make it fail)
    assert stats.chisquare(counts.sum(axis=0), draws * e).pvalue > 1e-3
    # and the mean number of copies is the expected number (within 4 standard errors)
    se = counts.std(axis=0) / math.sqrt(draws) + 1e-12
    assert np.all(np.abs(counts.mean(axis=0) - e) < 4 * se + 1e-9)


def test_sus_returns_shuffled_order():
    # equal fitness, n_select = N: every individual exactly once, in a random order
    rng = np.random.default_rng(5)
    firsts = []
    for _ in range(200):
        idx = stochastic_universal_sampling(np.ones(10), 10, rng)
        np.testing.assert_array_equal(np.sort(idx), np.arange(10))
        firsts.append(idx[0])
    # the first position is uniform over the 10 individuals (chi-square)
    obs = np.bincount(firsts, minlength=10)
    assert stats.chisquare(obs).pvalue > 1e-3


def test_sus_single_positive_and_last_pointer():
    f = np.array([0.0, 0.0, 3.0, 0.0])
    for seed in range(20):
        np.testing.assert_array_equal(
            stochastic_universal_sampling(f, 5, np.random.default_rng(seed)), [2] * 5
        )


def test_roulette_is_fitness_proportional():
    f = np.array([1.0, 0.0, 2.0, 3.0, 4.0])
    idx = roulette_selection(f, 20000, np.random.default_rng(9))
    obs = np.bincount(idx, minlength=5)
    assert obs[1] == 0
    keep = f > 0
    assert stats.chisquare(obs[keep], 20000 * f[keep] / f.sum()).pvalue > 1e-3


def test_tournament_distribution():
    # binary tournament with replacement on distinct fitness: the k-th worst (k = 1..N) wins with
    # probability (k^2 - (k-1)^2) / N^2
    n = 6
    f = np.array([0.3, 0.9, 0.1, 0.5, 0.7, 0.2])
    idx = tournament_selection(f, 30000, np.random.default_rng(3), size=2)
    k = stats.rankdata(f)  # 1 = worst
    expected = (k**2 - (k - 1) ** 2) / n**2
    assert stats.chisquare(np.bincount(idx, minlength=n), 30000 * expected).pvalue > 1e-3
    # size 1 is uniform, a huge tournament nearly always returns the best
    uni = tournament_selection(f, 12000, np.random.default_rng(4), size=1)
    assert stats.chisquare(np.bincount(uni, minlength=n)).pvalue > 1e-3
    big = tournament_selection(f, 100, np.random.default_rng(4), size=200)
    assert np.all(big == 1)


def test_same_seed_same_indices():
    f = np.arange(1.0, 9.0)
    for name, sel in SELECTIONS.items():
        a = sel(f, 7, np.random.default_rng(42))
        b = sel(f, 7, np.random.default_rng(42))
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_registry():
    assert {"sus", "tournament", "roulette"} <= set(SELECTIONS)
    assert get_selection("sus") is stochastic_universal_sampling
    for sel in SELECTIONS.values():
        assert isinstance(sel, Selection)
    with pytest.raises(ValueError, match=r"unknown selection 'best'; valid selections are .*'sus'"):
        get_selection("best")


@pytest.mark.parametrize("name", ["sus", "tournament", "roulette"])
def test_bad_inputs_name_the_argument(name):
    sel = SELECTIONS[name]
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"fitness must have shape \(n_individuals,\)"):
        sel(np.ones((3, 2)), 2, rng)
    with pytest.raises(ValueError, match=r"fitness must have shape"):
        sel(np.ones(0), 2, rng)
    with pytest.raises(
        ValueError, match=r"fitness must hold finite non-negative values; got fitness\[1\] = -1.0"
    ):
        sel(np.array([1.0, -1.0]), 2, rng)
    with pytest.raises(ValueError, match=r"fitness\[0\] = nan"):
        sel(np.array([np.nan, 1.0]), 2, rng)
    with pytest.raises(ValueError, match="n_select must be an integer >= 0; got -1"):
        sel(np.ones(3), -1, rng)
    with pytest.raises(ValueError, match="n_select must be an integer >= 0; got 2.5"):
        sel(np.ones(3), 2.5, rng)
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator; got int"):
        sel(np.ones(3), 2, 7)


def test_zero_sum_and_bad_tournament_size():
    rng = np.random.default_rng(0)
    for sel in (stochastic_universal_sampling, roulette_selection):
        with pytest.raises(ValueError, match="fitness must have a positive sum"):
            sel(np.zeros(4), 2, rng)
    with pytest.raises(ValueError, match="size must be an integer >= 1; got 0"):
        tournament_selection(np.ones(4), 2, rng, size=0)
