"""Mann-Whitney p-values and Holm's step-down correction, against hand computations."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments._significance import holm, mann_whitney_p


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
