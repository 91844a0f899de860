"""Multi-objective rankers and linear-ranking selection fitness.

A ranker maps objective values ``(N, M)`` (all minimised) to one rank per individual ``(N,)``,
lower is better (Nemes 2016, section 7; notes ``quadrotor-identification.md`` section 7):

``"block"`` (Fonseca and Fleming 1993)
    ``rank_i = 1 + #{j : j dominates i}``. Computed with packed bitsets: for every objective the
    set ``{j : f_jm <= f_im}`` is a prefix of that objective's sort order, so all N prefix sets are
    one cumulative OR over one-hot 64-bit words (for the first objective, after relabelling the
    individuals by their order in it, simply an index range); the AND over objectives, minus the
    exact duplicates of i, counts the dominators. Time ``O(M N^2 / 64)`` word operations (plus
    ``O(M N log N)`` sorting), memory bounded by processing the columns in chunks
    (``O(N * chunk / 8)`` bytes). A single objective uses an ``O(N log N)`` sort, and small
    populations (``N <= small_n``, default 64) a direct ``(N, N)`` comparison per objective.
``"slice"`` (non-dominated sorting, Goldberg 1989 / Srinivas and Deb 1994)
    The index of the front, starting at 1. Delegated to :func:`moocore.pareto_rank`
    (0-based; we add 1), which is ``O(N log N)`` for ``M = 2`` and peels one front at a time
    (``O(N^2 log^{M-2} N)``) for ``M >= 3``. Objectives holding ``+-inf`` are passed to moocore
    as dense per-objective ranks (same fronts), as moocore 0.3.2 crashes on ``-inf``.
``"quantity"`` (quantity dominance, the MMNGA of Nemes 2016)
    ``rank_i = -sum_j m_ij`` with ``m_ij`` = (#objectives where i is better than j) - (#objectives
    where i is worse). The sum separates per objective: for objective m it equals
    ``#{j: f_jm > f_im} - #{j: f_jm < f_im}``, which one argsort of the column and its tie
    groups give in ``O(N log N)``; total ``O(M N log N)``. No offset is added (apart from the
    NaN shift below): the returned value is exactly minus the score, in ``[-M (N-1), M (N-1)]``.
``"weighted-sum"``
    A scalar baseline: ``rank_i = sum_m w_m f_im`` (weights default to equal, ``1/M``). A row
    whose sum is undefined (``inf - inf``, ``0 * inf``) counts as failed, like a NaN row.

Ties and duplicates: "j dominates i" means ``f_j <= f_i`` in every objective and ``f_j < f_i``
in at least one, so duplicates never dominate each other and share their rank.

Failed evaluations: a row holding any NaN ranks strictly worse than every row without NaN, and
all such rows tie. For the Pareto rankers and quantity dominance this is the same as saying a
NaN row is worse than every non-NaN row in every objective and equal to the other NaN rows: block
gives it ``1 + n_finite``, slice the last front + 1, quantity ``M * n_finite`` (and every finite
row's quantity rank is shifted by ``-M * n_nan``, an order-preserving offset). Weighted sum gives
NaN rows a value above the largest finite sum (``inf`` if some sum is ``+inf``, tying with it).

:func:`linear_ranking` turns ranks into a selection fitness (the Sheffield GA toolbox's
``ranking``): positions 1 (worst) to N (best), ``fitness = 2 - SP + 2 (SP - 1)(pos - 1)/(N - 1)``,
tied ranks sharing the mean fitness of their positions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import moocore
import numpy as np

from evo.messages import shown
from evo.registry import Registry

__all__ = [
    "best_first",
    "Ranker",
    "RANKERS",
    "register_ranker",
    "get_ranker",
    "rank",
    "linear_ranking",
    "non_dominated",
    "BlockRanker",
    "SliceRanker",
    "QuantityDominanceRanker",
    "WeightedSumRanker",
]


@runtime_checkable
class Ranker(Protocol):
    """Maps objectives ``(N, M)`` (minimised) to ranks ``(N,)`` float64, lower is better."""

    def __call__(self, objectives: np.ndarray) -> np.ndarray: ...


RANKERS: Registry[Callable[..., Ranker]] = Registry("ranker")


def register_ranker(name: str) -> Callable[[Callable[..., Ranker]], Callable[..., Ranker]]:
    """Class decorator: register a ranker factory under ``name`` in :data:`RANKERS`."""
    return RANKERS.register(name)


def get_ranker(name: str, **params) -> Ranker:
    """Build the ranker registered as ``name`` with its parameters.

    Raises:
        ValueError: if ``name`` is unknown (the message lists the valid names) or a parameter is
            not accepted by that ranker.
    """
    return RANKERS.build(name, **params)


def rank(objectives: np.ndarray, method: str = "quantity", **params) -> np.ndarray:
    """Rank individuals by ``method`` (see the module docstring); lower is better.

    Args:
        objectives: ``(N, M)`` objective values, all minimised; NaN marks a failed evaluation.
        method: a name registered in :data:`RANKERS` ("block", "slice", "quantity",
            "weighted-sum", ...).
        **params: parameters of the ranker (e.g. ``weights`` for "weighted-sum").

    Returns:
        float64 array ``(N,)``.
    """
    return get_ranker(method, **params)(objectives)


# ----------------------------------------------------------------------------------------------
# helpers


def _as_objectives(objectives: np.ndarray) -> np.ndarray:
    try:
        arr = np.asarray(objectives, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"objectives must be a numeric array of shape (n_individuals, n_objectives); got "
            f"{type(objectives).__name__}"
        ) from None
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(
            f"objectives must have shape (n_individuals, n_objectives) with n_objectives >= 1; "
            f"got shape {arr.shape}"
        )
    return arr


def _split_nan(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (mask of rows with NaN, the sub-array of the other rows)."""
    if not np.isnan(f).any():  # one flat pass: much cheaper than a row-wise any when clean
        return np.zeros(f.shape[0], dtype=bool), f
    bad = np.isnan(f).any(axis=1)
    return bad, f[~bad]


def _finite_for_moocore(f: np.ndarray) -> np.ndarray:
    """Replace every column holding ``+-inf`` by its dense ranks (order and ties preserved).

    Pareto relations depend only on the order within each objective, so this changes no rank;
    moocore 0.3.2 crashes (segmentation fault) on ``-inf`` with three or more objectives.
    """
    finite = np.isfinite(f)
    if finite.all():
        return f
    out = f.copy()
    for k in np.flatnonzero(~finite.all(axis=0)):  # a loop over objectives only
        out[:, k] = np.unique(f[:, k], return_inverse=True)[1]
    return out


def _run_bounds(new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Given ``new[k]`` = position k starts a run, return each position's run first and last index."""
    n = new.shape[0]
    idx = np.arange(n)
    end = np.empty(n, dtype=bool)
    end[-1:] = True
    end[:-1] = new[1:]
    first = np.maximum.accumulate(np.where(new, idx, 0))
    last = np.minimum.accumulate(np.where(end, idx, n - 1)[::-1])[::-1]
    return first, last


def _tie_bounds(sorted_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each position k of a sorted 1-D array: first and last index of its run of equal values."""
    new = np.empty(sorted_values.shape[0], dtype=bool)
    new[:1] = True
    np.not_equal(sorted_values[1:], sorted_values[:-1], out=new[1:])
    return _run_bounds(new)


def _duplicate_counts(f: np.ndarray) -> np.ndarray:
    """Number of rows equal to row i (including i itself), by one lexsort."""
    n = f.shape[0]
    order = np.lexsort(f.T[::-1])
    s = f[order]
    new = np.empty(n, dtype=bool)
    new[:1] = True
    np.any(s[1:] != s[:-1], axis=1, out=new[1:])
    group = np.cumsum(new) - 1
    counts = np.bincount(group)
    out = np.empty(n, dtype=np.int64)
    out[order] = counts[group]
    return out


def _weak_dominator_counts(f: np.ndarray, max_bytes: int = 1 << 21) -> np.ndarray:
    """``#{j : f_j <= f_i in every objective}`` (including i) with packed bitsets, O(M N^2 / 64).

    Individuals are relabelled by their sorted position in objective 0, so that
    ``{j : f_j0 <= f_i0}`` is the index prefix ``[0, last0_i]`` (``last0_i`` the end of i's tie
    group): objective 0 needs no bitset, and a column chunk only concerns the rows whose prefix
    reaches it (about half of them on average). Each other objective k gives, for every
    sorted position p, the set of chunk members at positions ``<= p`` (one cumulative OR of
    one-hot words), read at i's last tied position and ANDed in.
    """
    n, m = f.shape
    order0 = np.argsort(f[:, 0], kind="stable")
    g = f[order0]
    _, last0 = _tie_bounds(g[:, 0])
    orders = np.empty((m - 1, n), dtype=np.int64)
    pos_last = np.empty((m - 1, n), dtype=np.int64)
    for k in range(1, m):  # a loop over objectives
        order = np.argsort(g[:, k], kind="stable")
        _, last = _tie_bounds(g[order, k])
        orders[k - 1] = order
        pos_last[k - 1, order] = last
    # column chunks of ``chunk_words`` 64-bit words; three (n, chunk_words) buffers are reused
    words_total = -(-n // 64)
    chunk_words = max(1, min(words_total, max_bytes // (3 * 8 * n)))
    chunk_cols = 64 * chunk_words
    n_chunks = -(-words_total // chunk_words)
    onehot = np.empty((n, chunk_words), dtype=np.uint64)
    gathered = np.empty_like(onehot)
    acc = np.empty_like(onehot)
    counts = np.zeros(n, dtype=np.int64)
    one = np.uint64(1)
    all_ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    word_index = np.arange(chunk_words)
    # per objective: sorted positions grouped by the column chunk of the individual there
    groups = []
    for k in range(m - 1):
        chunk_of = orders[k] // chunk_cols
        by_chunk = np.argsort(chunk_of, kind="stable")
        bounds = np.searchsorted(chunk_of[by_chunk], np.arange(n_chunks + 1))
        groups.append((by_chunk, bounds))
    for ci in range(n_chunks):
        w0 = ci * chunk_words
        w = min(chunk_words, words_total - w0)
        c0 = 64 * w0
        c_last = min(c0 + 64 * w, n) - 1
        r0 = int(np.searchsorted(last0, c0, side="left"))  # rows whose prefix reaches the chunk
        a = acc[r0:, :w]
        # objective 0: chunk columns [c0, min(last0_i, c_last)] as a bit range
        local = np.minimum(last0[r0:], c_last) - c0
        top_word = local >> 6
        top_bits = all_ones >> (np.uint64(63) - (local & 63).astype(np.uint64))
        before = word_index[:w] < top_word[:, None]
        a[:] = np.where(before, all_ones, np.uint64(0))
        a[np.arange(n - r0), top_word] = top_bits
        for k in range(m - 1):
            by_chunk, bounds = groups[k]
            rows = by_chunk[bounds[ci] : bounds[ci + 1]]
            local_k = orders[k][rows] - c0
            buf = onehot[:, :w]
            buf.fill(0)
            buf[rows, local_k >> 6] = one << (local_k & 63).astype(np.uint64)
            np.bitwise_or.accumulate(buf, axis=0, out=buf)
            target = gathered[r0:, :w]
            np.take(buf, pos_last[k, r0:], axis=0, out=target)
            np.bitwise_and(a, target, out=a)
        counts[r0:] += np.bitwise_count(a).sum(axis=1, dtype=np.int64)
    out = np.empty(n, dtype=np.int64)
    out[order0] = counts
    return out


# ----------------------------------------------------------------------------------------------
# rankers


@register_ranker("block")
class BlockRanker:
    """Fonseca-Fleming ranking: ``1 + #{j : j Pareto-dominates i}``.

    Args:
        max_bytes: memory bound of the bitset work arrays (the columns are processed in chunks).
        small_n: populations of at most this many individuals compare all pairs directly, one
            ``(N, N)`` boolean array per objective (faster than the bitsets for island-sized N);
            0 always uses the bitsets.
    """

    def __init__(self, max_bytes: int = 1 << 21, small_n: int = 64) -> None:
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 1024:
            raise ValueError(f"max_bytes must be an integer >= 1024; got {max_bytes!r}")
        if isinstance(small_n, bool) or not isinstance(small_n, int) or not 0 <= small_n <= 4096:
            raise ValueError(f"small_n must be an integer in [0, 4096]; got {small_n!r}")
        self.max_bytes = max_bytes
        self.small_n = small_n

    def __call__(self, objectives: np.ndarray) -> np.ndarray:
        f = _as_objectives(objectives)
        bad, good = _split_nan(f)
        n_good = good.shape[0]
        out = np.empty(f.shape[0], dtype=np.float64)
        if n_good:
            if good.shape[1] == 1:
                col = good[:, 0]
                dominators = np.searchsorted(np.sort(col), col, side="left")
            elif n_good <= self.small_n:
                # [j, i]: f_j <= f_i everywhere and f_j < f_i somewhere (a loop over objectives)
                col = good[:, 0]
                weakly = col[:, None] <= col[None, :]
                strictly = col[:, None] < col[None, :]
                for k in range(1, good.shape[1]):
                    col = good[:, k]
                    weakly &= col[:, None] <= col[None, :]
                    strictly |= col[:, None] < col[None, :]
                dominators = np.count_nonzero(weakly & strictly, axis=0)
            else:
                dominators = _weak_dominator_counts(good, self.max_bytes) - _duplicate_counts(good)
            out[~bad] = 1.0 + dominators
        out[bad] = 1.0 + n_good
        return out


@register_ranker("slice")
class SliceRanker:
    """Non-dominated sorting: the index of i's front, starting at 1 (via moocore.pareto_rank).

    moocore's ranks are 0-based (1 is added). Columns holding ``+-inf`` are replaced by their
    dense ranks before the call (the same fronts; moocore 0.3.2 crashes on ``-inf``).
    """

    def __call__(self, objectives: np.ndarray) -> np.ndarray:
        f = _as_objectives(objectives)
        bad, good = _split_nan(f)
        out = np.empty(f.shape[0], dtype=np.float64)
        worst = 0.0
        if good.shape[0]:
            fronts = moocore.pareto_rank(_finite_for_moocore(good)).astype(np.float64) + 1.0
            out[~bad] = fronts
            worst = fronts.max()
        out[bad] = worst + 1.0
        return out


@register_ranker("quantity")
class QuantityDominanceRanker:
    """Quantity dominance (Nemes 2016): minus the summed objective-wise wins minus losses."""

    def __call__(self, objectives: np.ndarray) -> np.ndarray:
        f = _as_objectives(objectives)
        n, m = f.shape
        bad, good = _split_nan(f)
        n_good = good.shape[0]
        n_bad = n - n_good
        out = np.empty(n, dtype=np.float64)
        if n_good:
            # objective k contributes (#greater - #less) = (n - 1) - (first + last), with
            # [first, last] the sorted positions of i's tie group: one scatter per objective
            columns = np.ascontiguousarray(good.T)
            spans = np.empty((m, n_good), dtype=np.int64)
            twice_position = None
            for k in range(m):  # a loop over objectives; each step is O(N log N)
                order = np.argsort(columns[k])
                s = columns[k][order]
                if np.all(s[1:] != s[:-1]):  # distinct values: first = last = sorted position
                    if twice_position is None:
                        twice_position = 2 * np.arange(n_good, dtype=np.int64)
                    spans[k, order] = twice_position
                else:
                    first, last = _tie_bounds(s)
                    spans[k, order] = first + last
            score = m * (n_good - 1) - spans.sum(axis=0)
            out[~bad] = -score.astype(np.float64) - m * n_bad
        out[bad] = float(m * n_good)
        return out


@register_ranker("weighted-sum")
class WeightedSumRanker:
    """Scalar baseline ``sum_m w_m f_im``.

    Args:
        weights: non-negative finite weights, one per objective (default equal weights 1/M).
    """

    def __init__(self, weights: Sequence[float] | np.ndarray | None = None) -> None:
        if weights is not None:
            w = np.asarray(weights, dtype=np.float64)
            if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(
                    f"weights must be a 1-D sequence of finite non-negative floats; got {shown(weights)}"
                )
            weights = w
        self.weights = weights

    def __call__(self, objectives: np.ndarray) -> np.ndarray:
        f = _as_objectives(objectives)
        m = f.shape[1]
        w = np.full(m, 1.0 / m) if self.weights is None else self.weights
        if w.shape[0] != m:
            raise ValueError(
                f"weights must have one entry per objective ({m}); got {w.shape[0]} weights"
            )
        with np.errstate(invalid="ignore"):
            sums = np.where(np.isnan(f), 0.0, f) @ w
        # a NaN objective, or a NaN sum (inf - inf, 0 * inf), counts as a failed evaluation
        bad = np.isnan(f).any(axis=1) | np.isnan(sums)
        sums = sums[~bad]
        out = np.empty(f.shape[0], dtype=np.float64)
        out[~bad] = sums
        if bad.any():
            finite = sums[np.isfinite(sums)]
            top = finite.max() if finite.size else 0.0
            out[bad] = np.inf if np.any(sums == np.inf) else top + max(1.0, abs(top))
        return out


# ----------------------------------------------------------------------------------------------
# fitness and fronts


def linear_ranking(ranks: np.ndarray, pressure: float = 1.5) -> np.ndarray:
    """Linear-ranking selection fitness (Sheffield GA toolbox ``ranking``).

    Individuals are sorted so that the worst (highest rank) has position 1 and the best position
    N; ``fitness = 2 - SP + 2 (SP - 1)(pos - 1)/(N - 1)``, so the best gets SP, the worst 2 - SP,
    and the fitness sums to N. Individuals with equal ranks share the mean fitness of the positions
    they occupy (NaN ranks count as the worst and tie among themselves).

    Args:
        ranks: ``(N,)`` ranks, lower is better.
        pressure: selection pressure SP in [1, 2].

    Returns:
        float64 ``(N,)`` fitness, higher is better; ``[1.0]`` when N == 1.
    """
    if isinstance(pressure, bool) or not isinstance(
        pressure, int | float | np.floating | np.integer
    ):
        raise ValueError(f"pressure must be a float in [1, 2]; got {shown(pressure)}")
    if not 1.0 <= float(pressure) <= 2.0:
        raise ValueError(f"pressure must be a float in [1, 2]; got {shown(pressure)}")
    sp = float(pressure)
    r = np.asarray(ranks, dtype=np.float64)
    if r.ndim != 1:
        raise ValueError(f"ranks must have shape (n_individuals,); got shape {r.shape}")
    n = r.shape[0]
    if n <= 1:
        return np.ones(n, dtype=np.float64)
    nan_rows = np.isnan(r)
    key = np.where(nan_rows, np.inf, r)
    order = np.lexsort((key, nan_rows))  # best first; NaN ranks after everything, even +inf
    s, s_nan = key[order], nan_rows[order]
    new = np.empty(n, dtype=bool)
    new[0] = True
    new[1:] = (s[1:] != s[:-1]) | (s_nan[1:] != s_nan[:-1])
    first, last = _run_bounds(new)
    mean_pos = n - (first + last) / 2.0  # sorted index 0 (best) is position N, index N-1 is 1
    fit = 2.0 - sp + 2.0 * (sp - 1.0) * (mean_pos - 1.0) / (n - 1)
    out = np.empty(n, dtype=np.float64)
    out[order] = fit
    return out


def best_first(ranks: np.ndarray) -> np.ndarray:
    """Indices from best to worst rank (lower is better); NaN last; ties keep index order."""
    r = np.asarray(ranks, dtype=float)
    return np.argsort(np.where(np.isnan(r), np.inf, r), kind="stable")


def non_dominated(objectives: np.ndarray) -> np.ndarray:
    """Mask ``(N,)`` of the first front: rows no other row dominates (duplicates are kept).

    Rows holding NaN are never in the front.
    """
    f = _as_objectives(objectives)
    bad, good = _split_nan(f)
    out = np.zeros(f.shape[0], dtype=bool)
    if good.shape[0]:
        out[~bad] = moocore.is_nondominated(_finite_for_moocore(good), keep_weakly=True)
    return out
