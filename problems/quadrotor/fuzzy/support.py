"""Data support of a partition's knot intervals: every membership transition must hold samples.

Between two neighbouring knots of a partition, ``(0, b_1, ..., b_{K-2}, 1)`` in the normalised
input, the memberships change from one to the next. An interval that holds no training sample
(or only a handful) is not constrained by the data: no cross-validation fold can see it, and a
narrow one makes the memberships' slope, hence ``dD/dq`` and the Coriolis and centripetal
torques, as steep as the optimiser likes (docs/identification.md, "Longer GA runs can predict
worse"; issue 29 item 4). :func:`unsupported_interval` finds the first interval of a model's
partitions that holds less than a share ``min_share`` of the samples (at least one sample):
the B-spline scoring rejects such breakpoints before fitting
(:func:`problems.quadrotor.scoring.generalising.evaluate_generalising`), so a chromosome with
one scores as degenerate and a refined point with one is not kept.

A sample exactly on an interior knot belongs to the interval on its right, the last interval
is closed (as the memberships treat them); coincident knots make an empty interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "MIN_INTERVAL_SHARE",
    "interval_counts",
    "min_interval_samples",
    "unsupported_interval",
]

#: Default share of the samples every knot interval must hold (and at least one sample).
MIN_INTERVAL_SHARE = 0.01


def interval_counts(x_sorted: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Samples in each knot interval of ``(0, b, 1)``, shape ``(K - 1,)``.

    Args:
        x_sorted: ``(N,)`` normalised inputs in [0, 1], sorted ascending.
        b: ``(K - 2,)`` non-decreasing interior knots.
    """
    inner = np.searchsorted(x_sorted, np.asarray(b, dtype=np.float64), side="left")
    edges = np.concatenate([[0], inner, [x_sorted.shape[0]]])
    return np.diff(edges)


def min_interval_samples(n_samples: int, min_share: float = MIN_INTERVAL_SHARE) -> int:
    """The fewest samples an interval may hold: ``ceil(min_share * n_samples)``, at least 1."""
    return max(1, math.ceil(min_share * n_samples - 1e-9))


def unsupported_interval(
    names: Sequence[str],
    x_sorted: Sequence[np.ndarray],
    bs: Sequence[np.ndarray],
    min_share: float = MIN_INTERVAL_SHARE,
) -> str:
    """``""``, or why the breakpoints are not supported: the first partition with an interval
    holding fewer than :func:`min_interval_samples` samples.

    Args:
        names: the partitions' names (e.g. ``"D23(phi)"``).
        x_sorted: per partition, its normalised training inputs, sorted ``(N,)``.
        bs: per partition, its interior knots ``(K_p - 2,)``.
        min_share: the share of the samples each interval must hold.
    """
    for name, xs, b in zip(names, x_sorted, bs, strict=True):
        if not len(b):
            continue
        need = min_interval_samples(xs.shape[0], min_share)
        counts = interval_counts(xs, b)
        low = np.flatnonzero(counts < need)
        if low.size:
            j = int(low[0])
            k = np.concatenate([[0.0], np.asarray(b, dtype=np.float64), [1.0]])
            return (
                f"knot interval [{k[j]:.4g}, {k[j + 1]:.4g}] of {name} (normalised) holds "
                f"{int(counts[j])} of {xs.shape[0]} training samples; every interval needs at "
                f"least {need} ({min_share:.0%})"
            )
    return ""
