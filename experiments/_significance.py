"""Two-sample and paired tests, and a multiple-comparison correction.

**Paired** (the sweep's verdict, :func:`paired_comparison`): a candidate configuration and the
default run on the same fresh GA seeds, one test error each per seed. The test is the
two-sided Wilcoxon signed-rank test (``scipy.stats.wilcoxon``) on the per-seed differences of
``log10`` errors, not the paired t-test: the per-seed errors are far from normal (the nested
final choice falls back on the same seed-free model in many seeds, so differences are often
tied or equal), and the signed-rank test needs no distribution assumption, only symmetry of
the differences. Its price is a floor on the p-value: ``2 / 2**n`` when all ``n`` differences
have one sign, so ``n >= 6`` seeds are needed for p < 0.05 (n = 5: at best 0.0625). Zero
differences are dropped (``zero_method="wilcox"``). The effect size is the Hodges-Lehmann
estimate (the median of the Walsh averages ``(d_i + d_j) / 2, i <= j``), the estimator that
belongs to the signed-rank test, with its distribution-free confidence interval (the Walsh
averages at the ranks given by the signed-rank null distribution; the coverage actually
reached is reported, as the discrete distribution cannot hit 95 % exactly); both are shown as
error ratios ``10**d``.

**Unpaired** (the ablation's tables):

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
from dataclasses import dataclass

import numpy as np

__all__ = ["PairedComparison", "holm", "mann_whitney_p", "paired_comparison", "signed_rank_null"]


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


def signed_rank_null(n: int) -> np.ndarray:
    """``(n (n + 1) / 2 + 1,)`` probabilities of the signed-rank statistic ``T+ = t`` for ``n``
    untied non-zero differences under the null (each sign equally likely): the number of
    subsets of ``{1..n}`` summing to ``t``, over ``2**n``."""
    if n < 0:
        raise ValueError(f"n must be >= 0; got {n}")
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for k in range(1, n + 1):
        counts[k:] = counts[k:] + counts[:-k].copy()
    return counts / 2.0**n


@dataclass(frozen=True)
class PairedComparison:
    """A candidate against a reference on the same seeds (see the module docstring).

    Attributes:
        n: pairs with both values given (not NaN).
        n_nonzero: pairs whose values differ (the signed-rank test's sample).
        wins: pairs where the candidate is lower.
        p_value: two-sided Wilcoxon signed-rank p (1 when every pair is equal, NaN for n 0).
        ratio: Hodges-Lehmann estimate of candidate / reference (``10**`` of the median Walsh
            average of the ``log10`` differences); < 1: the candidate is lower.
        ratio_ci: its confidence interval ``(low, high)``.
        ci_level: the coverage of that interval (>= the asked level where n allows; else the
            widest interval, ``[min, max]`` Walsh average, and its coverage).
    """

    n: int
    n_nonzero: int
    wins: int
    p_value: float
    ratio: float
    ratio_ci: tuple[float, float]
    ci_level: float

    def to_dict(self) -> dict:
        return {
            "n": self.n,
            "n_nonzero": self.n_nonzero,
            "wins": self.wins,
            "test": "two-sided Wilcoxon signed-rank on log10 errors",
            "p_value": self.p_value,
            "ratio": self.ratio,
            "ratio_ci": list(self.ratio_ci),
            "ci_level": self.ci_level,
        }


def paired_comparison(
    candidate: Sequence[float], reference: Sequence[float], level: float = 0.95
) -> PairedComparison:
    """Wilcoxon signed-rank test and Hodges-Lehmann ratio of paired positive values (errors).

    Args:
        candidate: ``(n,)`` values of the candidate, one per seed (> 0; inf: a failed run).
        reference: ``(n,)`` the reference's on the same seeds.
        level: the confidence interval's nominal coverage, in (0, 1).

    Raises:
        ValueError: lengths differ, a value is <= 0, or ``level`` is outside (0, 1).
    """
    from scipy.stats import wilcoxon

    a = np.asarray(candidate, dtype=float)
    b = np.asarray(reference, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(
            f"candidate and reference must be two (n,) arrays; got shapes {a.shape}, {b.shape}"
        )
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    keep = ~(np.isnan(a) | np.isnan(b))
    a, b = a[keep], b[keep]
    if np.any(a <= 0) or np.any(b <= 0):
        raise ValueError("paired values must be > 0 (errors; inf for a failed run)")
    big = np.log10(np.finfo(float).max) / 4  # a failed run: worse than any finite error
    d = np.clip(np.log10(a), -big, big) - np.clip(np.log10(b), -big, big)
    n, nz = int(d.size), int(np.count_nonzero(d))
    wins = int(np.sum(d < 0))
    if n == 0:
        return PairedComparison(0, 0, 0, math.nan, math.nan, (math.nan, math.nan), math.nan)
    p = 1.0 if nz == 0 else float(wilcoxon(d[d != 0], alternative="two-sided").pvalue)
    walsh = np.sort(((d[:, None] + d[None, :]) / 2.0)[np.triu_indices(n)])
    # CI [W_(k), W_(M+1-k)] covers 1 - 2 P(T+ <= k - 1): the largest k keeping >= level
    cdf = np.cumsum(signed_rank_null(n))
    ok = np.flatnonzero(2.0 * cdf <= 1.0 - level + 1e-12)
    k = 1 if ok.size == 0 else int(ok.max()) + 1
    k = min(k, (walsh.size + 1) // 2)
    coverage = float(1.0 - 2.0 * cdf[k - 1])
    low, high = walsh[k - 1], walsh[walsh.size - k]
    return PairedComparison(
        n, nz, wins, p, float(10.0 ** np.median(walsh)), (10.0**low, 10.0**high), coverage
    )
