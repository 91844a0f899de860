"""Diversity measures: the secondary key that keeps a population spread within a rank.

A ranker (:mod:`evo.ranking`) orders individuals by convergence; among individuals of equal
rank a diversity measure prefers those in sparse regions of objective space. A measure maps the
objectives ``(N, M)`` and a group label per individual ``(N,)`` (individuals of equal rank share
a group) to a diversity ``(N,)``, higher is more isolated, computed within each group only.
:func:`rank_with_diversity` combines both into one lower-is-better rank, so every consumer of
ranks (selection fitness, reinsertion, migration) uses (rank, diversity) lexicographically: the
crowded comparison of NSGA-II for any ranker.

``"crowding"`` (Deb, Pratap, Agarwal and Meyarivan 2002, NSGA-II, section III-B)
    The sum over objectives of the normalised side length of the cuboid formed by an
    individual's two neighbours in that objective, within its group; the extremes of each
    objective (and groups of one or two) get ``inf``. Vectorised over all groups at once: one
    lexsort by (group, objective) per objective.
``"reference-directions"`` (the niching of NSGA-III, Deb and Jain 2014, section IV)
    Objectives normalised per group by the ideal point and the group's range, each individual
    associated with its nearest Das-Dennis reference direction (perpendicular distance,
    :func:`das_dennis`); within a niche members are ordered by that distance. The diversity is
    ``-(position in its niche)``, ties broken by the distance: the closest member of every niche
    comes before any second member, so truncation keeps one individual per reference direction
    first (the non-iterative form of NSGA-III's niche-preservation).
``"hv-contribution"`` (the exclusive hypervolume contribution of SMS-EMOA, Beume, Naujoks and
    Emmerich 2007)
    Per group, :func:`moocore.hypervolume`-based contributions (:func:`moocore.hv_contributions`)
    with a reference point 10 % beyond the group's worst value in every objective; each
    objective's best individual gets ``inf`` so the extremes survive.
``"auto"``
    The hypervolume contribution up to 3 objectives, the reference-direction niching above
    (:class:`ObjectiveCountChoice`; the ``general`` preset's diversity).
``"clearing"`` (Petrowski 1996)
    Acts on the primary key rather than within ranks (:class:`Clearing`): the best individual
    of each niche of radius sigma first, the cleared ones after, so that rankers which rarely
    tie (quantity dominance, the weighted sum) keep a spread front.

Failed evaluations (rows with NaN) get diversity ``-inf``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import combinations
from typing import Protocol, runtime_checkable

import moocore
import numpy as np

from evo.registry import Registry

__all__ = [
    "Diversity",
    "DIVERSITIES",
    "get_diversity",
    "crowding_distance",
    "ReferenceDirectionNiching",
    "HypervolumeContribution",
    "ObjectiveCountChoice",
    "Clearing",
    "das_dennis",
    "rank_with_diversity",
]


@runtime_checkable
class Diversity(Protocol):
    """``diversity(objectives (N, M), groups (N,) int) -> (N,) float64``, higher is more isolated."""

    def __call__(self, objectives: np.ndarray, groups: np.ndarray) -> np.ndarray: ...


DIVERSITIES: Registry[Callable[..., Diversity]] = Registry("diversity", "diversities")


def get_diversity(name: str, **params) -> Diversity:
    """Build the diversity measure registered as ``name`` (unknown names list the valid ones)."""
    return DIVERSITIES.build(name, **params)


def _group_bounds(groups_sorted: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each sorted position: the first and last position of its group."""
    n = groups_sorted.shape[0]
    idx = np.arange(n)
    new = np.ones(n, dtype=bool)
    new[1:] = groups_sorted[1:] != groups_sorted[:-1]
    end = np.ones(n, dtype=bool)
    end[:-1] = new[1:]
    first = np.maximum.accumulate(np.where(new, idx, 0))
    last = np.minimum.accumulate(np.where(end, idx, n - 1)[::-1])[::-1]
    return first, last


def crowding_distance(objectives: np.ndarray, groups: np.ndarray | None = None) -> np.ndarray:
    """Crowding distance of Deb et al. (2002) within each group.

    Args:
        objectives: ``(N, M)`` finite objectives (minimised).
        groups: ``(N,)`` integer labels; the distance is computed among members of one group
            (None: one group).

    Returns:
        float64 ``(N,)``: ``sum_m (f_m[next] - f_m[prev]) / (max_m - min_m)`` over the group's
        sort order in each objective, ``inf`` for each objective's first and last member;
        an objective constant within a group adds 0.
    """
    f = np.asarray(objectives, dtype=np.float64)
    n, m = f.shape
    g = np.zeros(n, dtype=np.int64) if groups is None else np.asarray(groups, dtype=np.int64)
    out = np.zeros(n, dtype=np.float64)
    if n == 0:
        return out
    for k in range(m):  # a loop over objectives; each step is one lexsort
        order = np.lexsort((f[:, k], g))
        s = f[order, k]
        first, last = _group_bounds(g[order])
        span = s[last] - s[first]
        pos = np.arange(n)
        inner = (pos > first) & (pos < last)
        gap = np.zeros(n)
        prev = np.maximum(pos - 1, 0)
        nxt = np.minimum(pos + 1, n - 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            gap[inner] = np.where(
                span[inner] > 0, (s[nxt[inner]] - s[prev[inner]]) / span[inner], 0.0
            )
        gap[~inner] = np.inf
        out[order] += gap
    return out


DIVERSITIES.register("crowding", lambda: crowding_distance)


def das_dennis(n_partitions: int, n_objectives: int) -> np.ndarray:
    """Das and Dennis (1998) reference directions: all points of the unit simplex on a grid.

    Args:
        n_partitions: H, the number of divisions of each axis (>= 1).
        n_objectives: M (>= 1).

    Returns:
        float64 ``(C(H + M - 1, M - 1), M)`` points with coordinates in ``{0, 1/H, ..., 1}``
        summing to 1 (stars and bars: the bar positions are a combination).
    """
    if isinstance(n_partitions, bool) or not isinstance(n_partitions, int) or n_partitions < 1:
        raise ValueError(f"n_partitions must be an integer >= 1; got {n_partitions!r}")
    if isinstance(n_objectives, bool) or not isinstance(n_objectives, int) or n_objectives < 1:
        raise ValueError(f"n_objectives must be an integer >= 1; got {n_objectives!r}")
    h, m = n_partitions, n_objectives
    positions = list(combinations(range(h + m - 1), m - 1))
    bars = np.array(positions, dtype=np.int64).reshape(len(positions), m - 1)
    edges = np.column_stack([np.full(len(bars), -1), bars, np.full(len(bars), h + m - 1)]).astype(
        np.int64
    )
    return (np.diff(edges, axis=1) - 1) / h


class ReferenceDirectionNiching:
    """NSGA-III niching (Deb and Jain 2014) as a diversity: one individual per direction first.

    Args:
        n_partitions: Das-Dennis divisions H; None chooses the largest H with at most
            ``max_directions`` directions for the run's number of objectives.
        max_directions: the bound used when ``n_partitions`` is None (default 100).
    """

    def __init__(
        self,
        n_partitions: int | None = None,
        max_directions: int = 100,
        theta: float | None = None,
    ) -> None:
        if theta is not None and (
            isinstance(theta, bool) or not isinstance(theta, int | float) or not theta >= 0
        ):
            raise ValueError(f"theta must be a float >= 0 or None; got {theta!r}")
        self.theta = None if theta is None else float(theta)
        if n_partitions is not None:
            das_dennis(n_partitions, 1)  # validates
        if isinstance(max_directions, bool) or not isinstance(max_directions, int):
            raise ValueError(f"max_directions must be an integer >= 2; got {max_directions!r}")
        if max_directions < 2:
            raise ValueError(f"max_directions must be an integer >= 2; got {max_directions!r}")
        self.n_partitions = n_partitions
        self.max_directions = max_directions
        self._directions: dict[int, np.ndarray] = {}

    def directions(self, n_objectives: int) -> np.ndarray:
        """The unit reference directions ``(D, M)`` used for ``n_objectives`` objectives."""
        if n_objectives not in self._directions:
            h = self.n_partitions
            if h is None:
                h = 1
                while math.comb(h + n_objectives, n_objectives - 1) <= self.max_directions:
                    h += 1
            w = das_dennis(h, n_objectives)
            self._directions[n_objectives] = w / np.linalg.norm(w, axis=1, keepdims=True)
        return self._directions[n_objectives]

    def __call__(self, objectives: np.ndarray, groups: np.ndarray) -> np.ndarray:
        f = np.asarray(objectives, dtype=np.float64)
        n, m = f.shape
        g = np.asarray(groups, dtype=np.int64)
        out = np.zeros(n)
        if n == 0:
            return out
        _, inverse = np.unique(g, return_inverse=True)
        n_groups = int(inverse.max()) + 1
        low = np.full((n_groups, m), np.inf)
        high = np.full((n_groups, m), -np.inf)
        np.minimum.at(low, inverse, f)
        np.maximum.at(high, inverse, f)
        span = high - low
        span[span <= 0] = 1.0
        z = (f - low[inverse]) / span[inverse]
        w = self.directions(m)
        along = z @ w.T  # (N, D) projections on the unit directions
        perpendicular = np.sum(z * z, axis=1)[:, None] - along * along
        niche = np.argmin(perpendicular, axis=1)
        distance = np.sqrt(np.maximum(perpendicular[np.arange(n), niche], 0.0))
        if self.theta is not None:  # PBI: the distance along the direction plus theta x across
            distance = along[np.arange(n), niche] + self.theta * distance
        # position of each individual within its (group, niche), closest first
        order = np.lexsort((distance, niche, inverse))
        key = inverse[order] * w.shape[0] + niche[order]
        first = np.maximum.accumulate(np.where(np.r_[True, key[1:] != key[:-1]], np.arange(n), 0))
        position = np.empty(n)
        position[order] = np.arange(n) - first
        # -(position) first; the distance (scaled below 1) separates equal positions
        out = -position - distance / (1.0 + distance)
        return out


DIVERSITIES.register("reference-directions", ReferenceDirectionNiching)


class HypervolumeContribution:
    """Exclusive hypervolume contribution within each group (SMS-EMOA, Beume et al. 2007).

    When the engine truncates a group (the (mu + lambda) survival's last admitted rank), it
    asks for :meth:`truncation_order` instead: SMS-EMOA's greedy removal, one least
    contributor at a time with the contributions computed again after each removal, which
    keeps better spread sets than removing the least contributors of one computation at once
    (one ``hv_contributions`` call per removed member, about 15 us for 150 members at 3
    objectives).

    Args:
        offset: the reference point is the group's worst value plus ``offset`` times its range
            in every objective (default 0.1).
        greedy_truncation: False keeps the one-shot contributions for truncation too.
    """

    def __init__(self, offset: float = 0.1, greedy_truncation: bool = True) -> None:
        if isinstance(offset, bool) or not isinstance(offset, int | float) or not offset > 0:
            raise ValueError(f"offset must be a float > 0; got {offset!r}")
        if not isinstance(greedy_truncation, bool):
            raise ValueError(f"greedy_truncation must be True or False; got {greedy_truncation!r}")
        self.offset = float(offset)
        if not greedy_truncation:  # the one-shot contributions everywhere (the general-v1 preset)
            self.truncation_order = None

    def _normalised(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        low, high = pts.min(axis=0), pts.max(axis=0)
        z = (pts - low) / np.where(high > low, high - low, 1.0)
        return z, np.full(z.shape[1], 1.0 + self.offset)

    def truncation_order(self, objectives: np.ndarray, n_remove: int) -> np.ndarray:
        """``(K,)`` diversities of one group from which ``n_remove`` members must go.

        The removed get ``0, 1, ..., n_remove - 1`` in their order of removal (least
        contributor of the remaining members first; each objective's best is never removed),
        the kept ``inf``. Removing a member can only raise the contributions of its
        neighbours, so after one computation several members are removed at once: in
        increasing contribution, as long as none is a neighbour (one of the ``2 M`` nearest
        in normalised objective space) of a member already removed in that round. Each one is
        then the least contributor the one-at-a-time rule would remove next, if only
        neighbours' contributions change; the rounds cost a few ``hv_contributions`` calls
        instead of one per removed member.
        """
        z, ref = self._normalised(np.asarray(objectives, dtype=np.float64))
        k = z.shape[0]
        step = np.full(k, np.inf)
        squares = (z * z).sum(axis=1)
        distance = squares[:, None] + squares[None, :] - 2.0 * (z @ z.T)
        n_near = min(2 * z.shape[1], k - 1)
        near = np.argpartition(distance, n_near, axis=1)[:, : n_near + 1]  # self included
        alive = np.ones(k, dtype=bool)
        removed = 0
        while removed < n_remove:  # rounds of independent removals
            index = np.flatnonzero(alive)
            contribution = moocore.hv_contributions(z[index], ref=ref)
            contribution[np.argmin(z[index], axis=0)] = np.inf  # the extremes stay
            touched = np.zeros(k, dtype=bool)
            for j in index[np.argsort(contribution, kind="stable")]:
                if touched[j] or removed == n_remove:
                    break
                step[j] = removed
                removed += 1
                alive[j] = False
                touched[near[j]] = True
                touched[np.flatnonzero((near == j).any(axis=1))] = True
        return step

    def __call__(self, objectives: np.ndarray, groups: np.ndarray) -> np.ndarray:
        f = np.asarray(objectives, dtype=np.float64)
        n = f.shape[0]
        g = np.asarray(groups, dtype=np.int64)
        out = np.full(n, np.inf)
        order = np.argsort(g, kind="stable")
        starts = np.flatnonzero(np.r_[True, g[order][1:] != g[order][:-1]])
        ends = np.r_[starts[1:], n]
        for a, b in zip(starts, ends, strict=True):  # a loop over groups of equal rank
            if b - a < 3:
                continue
            members = order[a:b]
            z, ref = self._normalised(f[members])
            contribution = moocore.hv_contributions(z, ref=ref)
            best = np.zeros(len(members), dtype=bool)
            best[np.argmin(z, axis=0)] = True
            out[members] = np.where(best, np.inf, contribution)
        return out


DIVERSITIES.register("hv-contribution", HypervolumeContribution)


class ObjectiveCountChoice:
    """SMS-EMOA's contribution for few objectives, NSGA-III's niching for many (``"auto"``).

    Exact hypervolume contributions cost little up to 3 objectives and grow steeply above
    (moocore's contributions of 200 points take about 0.1 s at 5 objectives, seconds at 8),
    so above ``max_hv_objectives`` the reference-direction niching of NSGA-III (Deb and Jain
    2014) is used: Das-Dennis directions, as many as fit in ``max_directions`` (126 at 5
    objectives, 120 at 8 for the default 130, about one per individual of a population of
    100 to 130), which costs ``O(N D M)``. Within a niche the members are ordered by the PBI
    of MOEA/D and theta-DEA (Zhang and Li 2007; Yuan, Xu, Wang and Yao 2016), the distance
    along the direction plus ``theta`` times the distance across it (theta 1: at 5 and 8
    objectives the front's convergence, not its spread, limits the hypervolume at 10,000
    evaluations; theta 1 gave higher hypervolumes than 2 and 5 on DTLZ2 and DTLZ4).

    Args:
        max_hv_objectives: the largest number of objectives given hypervolume contributions.
        max_directions: the bound on the reference directions above it.
        offset: the hypervolume contribution's reference offset.
        theta: the PBI penalty of the niching.
    """

    def __init__(
        self,
        max_hv_objectives: int = 3,
        max_directions: int = 130,
        offset: float = 0.1,
        theta: float = 1.0,
    ) -> None:
        if (
            isinstance(max_hv_objectives, bool)
            or not isinstance(max_hv_objectives, int)
            or max_hv_objectives < 1
        ):
            raise ValueError(
                f"max_hv_objectives must be an integer >= 1; got {max_hv_objectives!r}"
            )
        self.max_hv_objectives = max_hv_objectives
        self.hv_contribution = HypervolumeContribution(offset)
        self.niching = ReferenceDirectionNiching(max_directions=max_directions, theta=theta)

    def chosen(self, n_objectives: int) -> Diversity:
        """The measure used for ``n_objectives`` objectives."""
        if n_objectives <= self.max_hv_objectives:
            return self.hv_contribution
        return self.niching

    def __call__(self, objectives: np.ndarray, groups: np.ndarray) -> np.ndarray:
        return self.chosen(np.shape(objectives)[1])(objectives, groups)

    def truncation_order(self, objectives: np.ndarray, n_remove: int) -> np.ndarray:
        """The chosen measure's truncation order (the niching has none: its diversity)."""
        chosen = self.chosen(np.shape(objectives)[1])
        if getattr(chosen, "truncation_order", None) is not None:
            return chosen.truncation_order(objectives, n_remove)
        return chosen(objectives, np.zeros(len(objectives), dtype=np.int64))


DIVERSITIES.register("auto", ObjectiveCountChoice)


class Clearing:
    """Clearing (Petrowski 1996, "A clearing procedure as a niching method for genetic
    algorithms", ICEC) on the ranker's own order: a diversity acting on the primary key.

    The measures above only order individuals of equal rank, which rankers that rarely tie
    (quantity dominance, the weighted sum) never produce, so they collapse onto one region.
    Clearing instead changes the order itself: going through the valid individuals best first
    (the ranker's order, ties by index), each one not within ``sigma`` of an earlier winner is
    a winner (a niche capacity of one); winners come first, in the ranker's order, then the
    cleared individuals, in the ranker's order. Distances are Euclidean, in objective space
    normalised to ``[0, 1]`` by the individuals' range; ``sigma`` defaults to
    ``scale * n^(-1/(M-1))``, the spacing of ``n`` points over a front of dimension ``M - 1``.

    Args:
        radius: sigma in normalised objective space (None: the default above).
        scale: the factor of the default radius (default 1).
    """

    acts_on_rank = True

    def __init__(self, radius: float | None = None, scale: float = 1.0) -> None:
        for name, value in (("radius", radius), ("scale", scale)):
            if value is None and name == "radius":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise ValueError(f"{name} must be a float > 0; got {value!r}")
        self.radius = None if radius is None else float(radius)
        self.scale = float(scale)

    def winners(self, ranks: np.ndarray, objectives: np.ndarray) -> np.ndarray:
        """``(N,)`` True for the niche winners of finite ``ranks`` ``(N,)`` and objectives."""
        f = np.asarray(objectives, dtype=np.float64)
        n, m = f.shape
        low, high = f.min(axis=0), f.max(axis=0)
        z = (f - low) / np.where(high > low, high - low, 1.0)
        sigma = self.radius or self.scale * n ** (-1.0 / max(m - 1, 1))
        squares = (z * z).sum(axis=1)
        close = squares[:, None] + squares[None, :] - 2.0 * (z @ z.T) < sigma * sigma
        winner = np.zeros(n, dtype=bool)
        cleared = np.zeros(n, dtype=bool)
        for i in np.lexsort((np.arange(n), ranks)):  # sequential by definition: best first
            if not cleared[i]:
                winner[i] = True
                cleared |= close[i]
        return winner

    def __call__(self, objectives: np.ndarray, groups: np.ndarray) -> np.ndarray:
        # as a secondary key within equal ranks: 1 for a winner of its group, 0 if cleared
        f = np.asarray(objectives, dtype=np.float64)
        g = np.asarray(groups, dtype=np.int64)
        out = np.zeros(f.shape[0])
        for label in np.unique(g):
            members = np.flatnonzero(g == label)
            out[members] = self.winners(np.zeros(len(members)), f[members])
        return out

    def shared_ranks(self, ranks: np.ndarray, objectives: np.ndarray) -> np.ndarray:
        """1-based positions ``(N,)``: winners first, each part in the ranker's order."""
        cleared = ~self.winners(ranks, objectives)
        order = np.lexsort((np.arange(len(ranks)), ranks, cleared))
        position = np.empty(len(ranks))
        position[order] = np.arange(1, len(ranks) + 1, dtype=np.float64)
        return position


DIVERSITIES.register("clearing", Clearing)


def rank_with_diversity(
    ranks: np.ndarray,
    objectives: np.ndarray,
    diversity: Diversity | None,
    keep: int | None = None,
) -> np.ndarray:
    """Ranks refined by diversity within each rank: lexicographic (rank, -diversity).

    Args:
        ranks: ``(N,)`` ranks, lower is better (NaN worst).
        objectives: ``(N, M)`` the objectives the ranks came from (NaN rows are failures).
        diversity: a :class:`Diversity`, or None to return ``ranks`` unchanged.
        keep: how many of the best will be kept (a truncation's size), or None. When the
            diversity has a ``truncation_order(objectives, n_remove)`` (the hypervolume
            contribution's greedy removal), the rank that the cut falls in is ordered by it.

    Returns:
        float64 ``(N,)``: 1-based positions in the (rank, -diversity) order, equal pairs sharing
        the smaller position; NaN ranks stay NaN. None returns ``ranks`` itself.
    """
    if diversity is None:
        return ranks
    r = np.asarray(ranks, dtype=np.float64)
    f = np.asarray(objectives, dtype=np.float64)
    ok = ~np.isnan(r) & ~np.isnan(f).any(axis=1)
    out = np.full(r.shape[0], np.nan)
    if not ok.any():
        return out
    rr = r[ok]
    if getattr(diversity, "acts_on_rank", False):  # e.g. clearing: a new primary order
        out[ok] = diversity.shared_ranks(rr, f[ok])
        return out
    _, groups = np.unique(rr, return_inverse=True)
    d = np.asarray(diversity(f[ok], groups), dtype=np.float64)
    if d.shape != rr.shape:
        raise ValueError(f"diversity returned shape {d.shape}; expected {rr.shape}")
    if keep is not None and getattr(diversity, "truncation_order", None) is not None:
        counts = np.bincount(groups)
        above = np.cumsum(counts) - counts  # members of better ranks
        cut = np.flatnonzero((above < keep) & (above + counts > keep))
        if cut.size:
            members = groups == cut[0]
            n_remove = int(above[cut[0]] + counts[cut[0]] - keep)
            d[members] = diversity.truncation_order(f[ok][members], n_remove)
    key = np.where(np.isnan(d), -np.inf, d)
    order = np.lexsort((-key, groups))
    s_g, s_k = groups[order], key[order]
    new = np.r_[True, (s_g[1:] != s_g[:-1]) | (s_k[1:] != s_k[:-1])]
    first = np.maximum.accumulate(np.where(new, np.arange(order.shape[0]), 0))
    position = np.empty(order.shape[0])
    position[order] = first + 1.0
    out[ok] = position
    return out
