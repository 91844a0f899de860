"""Mann-Whitney p-values and Holm's step-down correction, against hand computations."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments._significance import holm, mann_whitney_p, paired_comparison, signed_rank_null


def test_holm_on_a_worked_example():
    # sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    out = holm([math.nan, 0.02, 0.01])
    assert math.isnan(out[0]) and out[1:] == pytest.approx([0.02, 0.02])


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8))
def test_holm_matches_its_definition(p):
    m = len(p)
    rank = {i: r for r, i in enumerate(sorted(range(m), key=lambda i: (p[i], i)))}
    expected = [
        max(min(1.0, (m - rank[j]) * p[j]) for j in range(m) if rank[j] <= rank[i])
        for i in range(m)
    ]
    assert holm(p) == pytest.approx(expected)


def test_mann_whitney_exact_p_by_enumeration():
    a, b = [1.0, 2.0, 3.5], [3.0, 4.0, 5.0, 6.0]
    # exact two-sided p: the share of the C(7, 3) splits whose U is at least as extreme
    pooled = a + b
    u_obs = sum(x > y for x in a for y in b)
    mean_u = len(a) * len(b) / 2
    splits = list(itertools.combinations(range(7), 3))
    extreme = 0
    for idx in splits:
        xa = [pooled[i] for i in idx]
        xb = [pooled[i] for i in range(7) if i not in idx]
        u = sum(x > y for x in xa for y in xb)
        extreme += abs(u - mean_u) >= abs(u_obs - mean_u)
    assert mann_whitney_p(a, b) == pytest.approx(extreme / len(splits))


def test_mann_whitney_edge_cases():
    assert mann_whitney_p([1.0, 1.0], [1.0]) == 1.0
    assert math.isnan(mann_whitney_p([math.nan], [1.0]))
    # "never reached the target" (inf) ranks above every finite value
    assert mann_whitney_p([np.inf, 10.0, 11.0, 12.0], [1.0, 2.0, 3.0, 4.0]) == pytest.approx(2 / 70)
    assert mann_whitney_p([np.inf, 0.5, 11.0, 12.0], [1.0, 2.0, 3.0, 4.0]) > 2 / 70


# ----------------------------------------------------------------- paired comparison


def _brute_null(n):
    """P(T+ = t) by enumerating every sign pattern of ranks 1..n."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    for signs in itertools.product((0, 1), repeat=n):
        counts[sum(r for r, s in zip(range(1, n + 1), signs, strict=True) if s)] += 1
    return counts / 2**n


@pytest.mark.parametrize("n", [1, 2, 5, 8])
def test_signed_rank_null_matches_enumeration(n):
    assert signed_rank_null(n) == pytest.approx(_brute_null(n))


def _brute_signed_rank_p(d):
    """Two-sided exact p of the signed-rank statistic for untied, non-zero d."""
    ranks = np.argsort(np.argsort(np.abs(d))) + 1
    t = ranks[d > 0].sum()
    null = _brute_null(len(d))
    lower, upper = null[: t + 1].sum(), null[t:].sum()
    return min(1.0, 2 * min(lower, upper))


def test_paired_comparison_p_and_hodges_lehmann_against_brute_force():
    rng = np.random.default_rng(3)
    reference = rng.uniform(0.5, 2.0, 7)
    candidate = reference * 10 ** rng.normal(-0.1, 0.1, 7)
    out = paired_comparison(candidate, reference)
    d = np.log10(candidate) - np.log10(reference)
    assert out.p_value == pytest.approx(_brute_signed_rank_p(d))
    walsh = [(d[i] + d[j]) / 2 for i in range(7) for j in range(i, 7)]
    assert out.ratio == pytest.approx(10 ** np.median(walsh))
    assert out.n == out.n_nonzero == 7 and out.wins == int(np.sum(d < 0))
    # the interval's coverage: 1 - 2 P(T+ <= k-1) for the k of its lower end
    k = int(np.searchsorted(np.sort(walsh), np.log10(out.ratio_ci[0]) - 1e-12)) + 1
    assert out.ci_level == pytest.approx(1 - 2 * _brute_null(7)[:k].sum())
    assert out.ci_level >= 0.95
    assert 1 - 2 * _brute_null(7)[: k + 1].sum() < 0.95  # and the narrowest such interval
    assert out.ratio_ci[0] <= out.ratio <= out.ratio_ci[1]


def test_paired_comparison_needs_six_seeds_for_p_below_005():
    # all differences of one sign: p = 2 / 2**n (0.0625 at n = 5, 0.03125 at n = 6)
    five = paired_comparison([1.0] * 5, [2.0] * 5)
    six = paired_comparison([1.0] * 6, [2.0] * 6)
    assert five.p_value == pytest.approx(0.0625) and six.p_value == pytest.approx(0.03125)
    assert six.ratio == pytest.approx(0.5) and six.ratio_ci == pytest.approx((0.5, 0.5))
    assert six.ci_level == pytest.approx(1 - 2 / 64)  # [min, max]: the widest interval


def test_paired_comparison_equal_pairs_and_failed_runs():
    same = paired_comparison([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert same.p_value == 1.0 and same.n_nonzero == 0 and same.ratio == 1.0
    failed = paired_comparison([math.inf, 1.0, 1.0, 1.0, 1.0, 1.0], [2.0] * 6)
    assert failed.wins == 5 and failed.ratio == pytest.approx(0.5)
    dropped = paired_comparison([math.nan, 1.0], [2.0, 2.0])
    assert dropped.n == 1
    with pytest.raises(ValueError, match="must be > 0"):
        paired_comparison([0.0], [1.0])
    with pytest.raises(ValueError, match="shapes"):
        paired_comparison([1.0, 2.0], [1.0])
