"""A design against a baseline on many test flights: medians, a paired test, the share of wins.

Issue 27's statistic. The errors are per (training flight, test flight, noise seed); per
training flight and test flight the median over the noise seeds is that flight's error, so
each test flight gives one pair (design, baseline). Over the test flights:

* the median error of each;
* the two-sided Wilcoxon signed-rank p-value of the paired differences
  (:func:`scipy.stats.wilcoxon`; exact for up to 50 pairs without ties);
* the share of test flights where the design's error is strictly lower.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.stats

__all__ = ["PairedComparison", "per_flight_errors", "paired_comparison"]


def per_flight_errors(rows: pd.DataFrame, method: str) -> pd.DataFrame:
    """``(test flight x training flight)`` errors of ``method``: the median over the noise seeds.

    Args:
        rows: columns ``method``, ``training``, ``flight``, ``seed``, ``error``.
    """
    missing = {"method", "training", "flight", "seed", "error"} - set(rows.columns)
    if missing:
        raise ValueError(f"rows lack the column(s) {sorted(missing)}")
    own = rows[rows["method"] == method]
    if own.empty:
        raise ValueError(f"no rows of method {method!r}")
    return own.pivot_table(index="flight", columns="training", values="error", aggfunc="median")


@dataclass(frozen=True)
class PairedComparison:
    """The design against one baseline over the test flights.

    Attributes:
        design_median, baseline_median: the medians over the flights.
        p_value: the two-sided Wilcoxon signed-rank p-value (1.0 when every pair is equal).
        wins: the share of flights where the design's error is lower.
        n: the number of flights.
    """

    design_median: float
    baseline_median: float
    p_value: float
    wins: float
    n: int

    @property
    def ratio(self) -> float:
        """``design_median / baseline_median``."""
        return self.design_median / self.baseline_median


def paired_comparison(design: np.ndarray, baseline: np.ndarray) -> PairedComparison:
    """Compare paired per-flight errors ``design`` and ``baseline``, each ``(n,)``, n >= 1."""
    d, b = np.asarray(design, dtype=float), np.asarray(baseline, dtype=float)
    if d.ndim != 1 or d.shape != b.shape or d.size < 1:
        raise ValueError(
            f"design and baseline must be paired errors of the same shape (n,); got {d.shape} "
            f"and {b.shape}"
        )
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(b))):
        raise ValueError("design and baseline errors must be finite")
    if np.all(d == b):
        p = 1.0
    else:
        p = float(scipy.stats.wilcoxon(d, b, alternative="two-sided").pvalue)
    return PairedComparison(
        float(np.median(d)), float(np.median(b)), p, float(np.mean(d < b)), int(d.size)
    )
