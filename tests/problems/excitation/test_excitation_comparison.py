"""The paired comparison of per-flight errors, against hand-computed values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from problems.excitation.comparison import paired_comparison, per_flight_errors


def test_all_wins_give_the_exact_two_sided_p_value():
    design = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    baseline = design + np.array([0.5, 1.5, 0.25, 2.0, 3.0, 1.0])  # distinct differences
    c = paired_comparison(design, baseline)
    # every signed rank positive: 1 of 2^6 sign patterns on each side
    assert c.p_value == pytest.approx(2 / 2**6)
    assert c.wins == 1.0 and c.n == 6
    assert c.design_median == 3.5 and c.baseline_median == pytest.approx(np.median(baseline))
    assert c.ratio == pytest.approx(3.5 / np.median(baseline))


def test_a_mixed_comparison_counts_the_share_and_equal_pairs_are_no_evidence():
    c = paired_comparison(np.array([1.0, 3.0, 2.0, 5.0]), np.array([2.0, 1.0, 4.0, 8.0]))
    assert c.wins == 0.75
    assert 0.05 < c.p_value <= 1.0
    assert paired_comparison(np.ones(3), np.ones(3)).p_value == 1.0
    with pytest.raises(ValueError, match="same shape"):
        paired_comparison(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match="finite"):
        paired_comparison(np.array([np.nan]), np.ones(1))


def test_per_flight_errors_take_the_median_over_the_seeds():
    rows = pd.DataFrame(
        {
            "method": ["m"] * 6 + ["other"],
            "training": ["a", "a", "a", "b", "b", "b", "a"],
            "flight": ["f"] * 7,
            "seed": [0, 1, 2, 0, 1, 2, 0],
            "error": [1.0, 5.0, 2.0, 7.0, 3.0, 4.0, 100.0],
        }
    )
    table = per_flight_errors(rows, "m")
    assert table.loc["f", "a"] == 2.0 and table.loc["f", "b"] == 4.0
    with pytest.raises(ValueError, match="no rows of method 'x'"):
        per_flight_errors(rows, "x")
    with pytest.raises(ValueError, match="lack the column"):
        per_flight_errors(rows.drop(columns="seed"), "m")
