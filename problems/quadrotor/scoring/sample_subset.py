"""A subset of a long flight log for the GA's evaluations, whose cost then does not grow with it.

A flight log of 10-20 minutes at 100-400 Hz holds 60,000-500,000 samples; consecutive samples of
a smooth flight carry nearly the same information about the 172 consequents, and the cost of one
evaluation grows linearly with the samples (every refinement step assembles and factorises the
``3N x P`` regression matrix). The GA therefore scores chromosomes on an evenly spread subset of
at most ``size`` samples, and the final model's consequents are refitted on every sample
(:func:`problems.quadrotor.scoring.streamed.streamed_refit`, without materialising the full matrix).

:func:`evaluation_subset` cuts the flight into ``size`` equal time buckets and keeps one sample per
non-empty bucket (the one nearest the bucket's centre), so the subset keeps the log's time
structure (the hold-out blocks and guard gaps of :mod:`problems.quadrotor.scoring.holdout` keep their
meaning); the samples where each attitude angle reaches its minimum and maximum replace their
bucket's choice, so the subset spans the log's attitude range exactly and its normalisation ranges
are the full log's.
"""

from __future__ import annotations

import numpy as np

from evo.messages import shown

__all__ = ["evaluation_subset"]


def evaluation_subset(t: np.ndarray, q: np.ndarray, size: int) -> np.ndarray:
    """Indices of at most ``size`` samples spread evenly in time, covering the range of ``q``.

    Args:
        t: ``(N,)`` increasing sample times [s].
        q: ``(N, 3)`` attitude (phi, theta, psi); the samples of each column's minimum and
            maximum are always kept.
        size: the largest subset, >= 6 (the range samples); ``size >= N`` keeps every sample.

    Returns:
        ``(n,)`` sorted int64 indices into the samples, ``n <= size``.

    Raises:
        ValueError: for a bad ``size``, mismatched shapes or times that do not increase.
    """
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 6:
        raise ValueError(f"size must be an integer >= 6 (the range samples); got {shown(size)}")
    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    n = t.shape[0]
    if t.ndim != 1 or q.shape != (n, 3):
        raise ValueError(f"t must be (N,) and q (N, 3); got shapes {t.shape} and {q.shape}")
    if n > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("t must be strictly increasing")
    if size >= n:
        return np.arange(n, dtype=np.int64)
    span = t[-1] - t[0]
    bucket = np.minimum(((t - t[0]) / span * size).astype(np.int64), size - 1)
    centre = t[0] + (bucket + 0.5) * span / size
    # per bucket, the sample nearest its centre: sort by (bucket, distance), first of each run
    order = np.lexsort((np.abs(t - centre), bucket))
    first = np.ones(n, dtype=bool)
    first[1:] = bucket[order[1:]] != bucket[order[:-1]]
    chosen = order[first]
    extremes = np.concatenate([np.argmin(q, axis=0), np.argmax(q, axis=0)])
    keep = np.ones(chosen.shape[0], dtype=bool)
    # the bucket of an extreme sample gives up its choice to it
    keep[np.isin(bucket[chosen], bucket[extremes])] = False
    extremes = np.unique(extremes)
    extra = np.count_nonzero(keep) + extremes.shape[0] - size
    if extra > 0:  # several extremes in one bucket: drop the kept samples nearest to them
        near = np.min(np.abs(t[chosen][:, None] - t[extremes][None]), axis=1)
        near[~keep] = np.inf
        keep[np.argsort(near, kind="stable")[:extra]] = False
    return np.unique(np.concatenate([chosen[keep], extremes])).astype(np.int64)
