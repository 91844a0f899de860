"""Two-sample tests with a multiple-comparison correction, for the ablation's tables.

Each arm of a table is compared with a baseline arm by the two-sided Mann-Whitney U test
(``scipy.stats.mannwhitneyu``, exact for small samples without ties), and the p-values of one
family (one problem and one metric) are adjusted by Holm's step-down method (Holm 1979): with
the m p-values sorted ascending, ``p_(i)`` becomes ``max_{j <= i} min(1, (m - j + 1) p_(j))``.
It controls the family-wise error rate at any dependence between the tests, and it is uniformly
more powerful than Bonferroni's ``m p``. (``scipy.stats.false_discovery_control`` offers only
the Benjamini-Hochberg/-Yekutieli false-discovery-rate corrections.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["holm", "mann_whitney_p"]


def mann_whitney_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided Mann-Whitney U p-value of samples ``a`` and ``b`` (NaNs dropped; +-inf kept as
    extreme values). NaN when a sample is empty; 1 when every value of both is the same."""
    from scipy.stats import mannwhitneyu

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    if a.size == 0 or b.size == 0:
        return math.nan
    both = np.concatenate([a, b])
    if np.all(both == both[0]):
        return 1.0
    big = np.finfo(float).max / 4  # ranks only: infinities become the largest finite values
    a, b = np.clip(a, -big, big), np.clip(b, -big, big)
    return float(mannwhitneyu(a, b, alternative="two-sided").pvalue)


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm-adjusted p-values ``(m,)`` in the input's order (NaNs stay NaN and do not count
    towards m)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    m = valid.size
    if m == 0:
        return out
    order = valid[np.argsort(p[valid], kind="stable")]
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out
