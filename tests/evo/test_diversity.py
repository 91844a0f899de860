"""Diversity measures against brute-force computations, and the (rank, diversity) order."""

from __future__ import annotations

import math

import moocore
import numpy as np
import pytest

from evo.diversity import (
    DIVERSITIES,
    Clearing,
    HypervolumeContribution,
    ReferenceDirectionNiching,
    crowding_distance,
    das_dennis,
    get_diversity,
    rank_with_diversity,
)
from evo.ranking import get_ranker


def brute_crowding(f: np.ndarray) -> np.ndarray:
    """Deb et al. (2002), Fig. 3, written as loops over one front."""
    n, m = f.shape
    d = np.zeros(n)
    for k in range(m):
        order = sorted(range(n), key=lambda i: (f[i, k], i))
        lo, hi = f[order[0], k], f[order[-1], k]
        d[order[0]] = d[order[-1]] = math.inf
        for pos in range(1, n - 1):
            i = order[pos]
            if hi > lo:
                d[i] += (f[order[pos + 1], k] - f[order[pos - 1], k]) / (hi - lo)
    return d


def test_crowding_matches_the_papers_loop_within_each_group():
    rng = np.random.default_rng(0)
    f = rng.random((40, 3))
    groups = rng.integers(0, 4, 40)
    got = crowding_distance(f, groups)
    for g in range(4):
        members = np.flatnonzero(groups == g)
        np.testing.assert_allclose(got[members], brute_crowding(f[members]), rtol=1e-12)


def test_crowding_of_an_evenly_spaced_front():
    x = np.linspace(0, 1, 5)
    f = np.column_stack([x, 1 - x])
    # inner points: (gap of 2 steps / range) in both objectives = 0.5 + 0.5
    np.testing.assert_allclose(crowding_distance(f), [np.inf, 1.0, 1.0, 1.0, np.inf])


@pytest.mark.parametrize(("h", "m"), [(1, 2), (4, 2), (12, 3), (5, 4)])
def test_das_dennis_is_the_whole_simplex_grid(h, m):
    w = das_dennis(h, m)
    assert w.shape == (math.comb(h + m - 1, m - 1), m)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    grid = np.rint(w * h).astype(int)
    np.testing.assert_allclose(grid / h, w)
    assert len({tuple(r) for r in grid}) == len(w)  # distinct
    with pytest.raises(ValueError, match="n_partitions must be an integer >= 1; got 0"):
        das_dennis(0, 3)


def test_reference_direction_niching_keeps_one_per_direction_first():
    niching = ReferenceDirectionNiching(n_partitions=4)
    w = das_dennis(4, 2)
    # two points per direction: one on it, one slightly off it; the normalisation (min 0, max 1
    # in each objective, set by the points on the directions) is the same with or without them
    on = w * 1.0
    off = 0.98 * w + 0.01
    f = np.vstack([on, off])
    d = niching(f, np.zeros(len(f), dtype=np.int64))
    assert np.all(d[: len(w)] > d[len(w) :].max())  # every first member before every second


def _front(n_objectives: int, n: int) -> np.ndarray:
    """``(n, M)`` mutually non-dominated points (M = 2: a convex curve; M = 3: on the plane
    ``sum f = 1``, where each objective's best and worst points are six distinct points)."""
    rng = np.random.default_rng(3)
    if n_objectives == 2:
        x = np.sort(rng.random(n))
        return np.column_stack([x, 1 - np.sqrt(x)])
    best = np.full((3, 3), 0.45) - 0.35 * np.eye(3)  # (0.1, 0.45, 0.45) and permutations
    worst = np.full((3, 3), 0.2) + 0.4 * np.eye(3)  # (0.6, 0.2, 0.2) and permutations
    inner = rng.dirichlet(np.full(3, 8.0), size=50 * n)
    inner = inner[((inner > 0.12) & (inner < 0.58)).all(axis=1)][: n - 6]
    return np.vstack([inner[:2], best, inner[2:4], worst, inner[4:]])


def _best_per_objective(f: np.ndarray) -> np.ndarray:
    """Mask of each objective's smallest value, found by sorting (minimised objectives)."""
    best = np.zeros(len(f), dtype=bool)
    for m in range(f.shape[1]):
        best[sorted(range(len(f)), key=lambda i: f[i, m])[0]] = True
    return best


@pytest.mark.parametrize("n_objectives", [2, 3])
def test_hv_contribution_matches_hypervolume_differences(n_objectives):
    # at 3 objectives an objective's worst point is not another's best, so marking the worst
    # points as the extremes (argmax for argmin) shows
    n = 12
    f = _front(n_objectives, n)
    got = HypervolumeContribution(offset=0.1)(f, np.zeros(n, dtype=np.int64))
    z = (f - f.min(axis=0)) / (f.max(axis=0) - f.min(axis=0))
    ref = np.full(n_objectives, 1.1)
    total = moocore.hypervolume(z, ref=ref)
    brute = np.array(
        [total - moocore.hypervolume(np.delete(z, i, axis=0), ref=ref) for i in range(n)]
    )
    extremes = _best_per_objective(f)
    if n_objectives == 3:
        worst = np.zeros(n, dtype=bool)
        worst[np.argmax(f, axis=0)] = True
        assert not (worst & extremes).any()  # the case the check needs
    assert np.all(np.isinf(got[extremes]))
    assert np.all(np.isfinite(got[~extremes]))
    np.testing.assert_allclose(got[~extremes], brute[~extremes], rtol=1e-10, atol=1e-14)


def test_hv_truncation_never_removes_an_objectives_best_at_3_objectives():
    f = _front(3, 20)
    order = HypervolumeContribution(offset=0.1).truncation_order(f, 20 - 3)
    kept = np.isinf(order)
    assert kept.sum() == 3
    assert np.array_equal(kept, _best_per_objective(f))  # only the three extremes remain


def test_rank_with_diversity_orders_by_rank_then_diversity():
    ranks = np.array([1.0, 1.0, 2.0, 1.0, np.nan, 2.0])
    f = np.arange(12.0).reshape(6, 2)
    fixed = {0: 0.5, 1: 3.0, 2: 1.0, 3: 3.0, 4: 9.0, 5: 2.0}

    def diversity(objectives, groups):
        return np.array([fixed[int(r[0] // 2)] for r in objectives])

    out = rank_with_diversity(ranks, f, diversity)
    # rank 1: individuals 1 and 3 (diversity 3, tied) then 0; rank 2: 5 then 2; NaN stays worst
    np.testing.assert_array_equal(out[[1, 3, 0, 5, 2]], [1, 1, 3, 4, 5])
    assert np.isnan(out[4])
    assert rank_with_diversity(ranks, f, None) is ranks


@pytest.mark.parametrize(
    "name", sorted(n for n in DIVERSITIES if not getattr(get_diversity(n), "acts_on_rank", False))
)
def test_every_diversity_refines_but_never_reorders_ranks(name):
    rng = np.random.default_rng(1)
    f = rng.random((60, 3))
    f[5] = np.nan
    ranks = get_ranker("slice")(f)
    out = rank_with_diversity(ranks, f, get_diversity(name))
    ok = ~np.isnan(out)
    assert not ok[5] and ok.sum() == 59
    # a better rank always keeps a better position
    r, o = ranks[ok], out[ok]
    assert np.all((r[:, None] < r[None, :]) <= (o[:, None] < o[None, :]))


def test_unknown_diversity_lists_the_valid_ones():
    with pytest.raises(
        ValueError, match="unknown diversity 'sharing'; valid diversities are 'auto', 'clearing'"
    ):
        get_diversity("sharing")


# ----------------------------------------------------------------------------- clearing, auto


def test_clearing_puts_niche_winners_first_hand_example():
    f = np.array([[0.0, 1.0], [0.01, 0.99], [0.5, 0.5], [1.0, 0.0], [0.52, 0.48], [np.nan, 0]])
    ranks = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    out = rank_with_diversity(ranks, f, Clearing(radius=0.1))
    # 0 clears 1, 2 clears 4, 3 wins: winners 0, 2, 3 in rank order, then 1, 4; NaN stays NaN
    np.testing.assert_array_equal(out[:5], [1, 4, 2, 3, 5])
    assert np.isnan(out[5])


def test_clearing_winners_are_sigma_apart_and_cover_the_cleared_brute_force():
    rng = np.random.default_rng(4)
    f = rng.random((80, 3))
    ranks = rng.integers(0, 20, 80).astype(float)
    sigma = 0.2
    clearing = Clearing(radius=sigma)
    winners = clearing.winners(ranks, f)
    z = (f - f.min(0)) / (f.max(0) - f.min(0))
    d = np.sqrt(((z[:, None, :] - z[None, :, :]) ** 2).sum(-1))
    order = sorted(range(80), key=lambda i: (ranks[i], i))
    place = {i: k for k, i in enumerate(order)}
    w = np.flatnonzero(winners)
    assert all(d[i, j] >= sigma for i in w for j in w if i != j)
    for i in np.flatnonzero(~winners):  # cleared by an earlier winner within sigma
        assert any(d[i, j] < sigma and place[j] < place[i] for j in w)
    out = clearing.shared_ranks(ranks, f)
    assert out[winners].max() < out[~winners].min()
    for part in (winners, ~winners):  # the ranker's order kept within each part
        r, o = ranks[part], out[part]
        assert np.all((r[:, None] < r[None, :]) <= (o[:, None] < o[None, :]))


def test_clearing_rejects_bad_parameters():
    with pytest.raises(ValueError, match="radius must be a float > 0; got 0"):
        Clearing(radius=0)
    with pytest.raises(ValueError, match="scale must be a float > 0; got -1"):
        Clearing(scale=-1)


def test_auto_uses_hv_contributions_up_to_three_objectives_and_niching_above():
    rng = np.random.default_rng(2)
    auto = get_diversity("auto")
    groups = np.zeros(40, dtype=np.int64)
    for m in (2, 3):
        f = rng.random((40, m))
        np.testing.assert_array_equal(auto(f, groups), get_diversity("hv-contribution")(f, groups))
    for m in (5, 8):
        f = rng.random((40, m))
        niching = get_diversity("reference-directions", max_directions=130, theta=1.0)
        np.testing.assert_array_equal(auto(f, groups), niching(f, groups))
        assert len(niching.directions(m)) == {5: 126, 8: 120}[m]


def brute_force_greedy_survivors(f, n_remove, offset=0.1):
    """SMS-EMOA's one-at-a-time removal with contributions from whole-set hypervolumes."""
    low, high = f.min(0), f.max(0)
    z = (f - low) / (high - low)
    ref = np.full(f.shape[1], 1 + offset)
    alive = list(range(len(f)))
    protected = set(np.argmin(z, axis=0).tolist())
    for _ in range(n_remove):
        total = moocore.hypervolume(z[alive], ref=ref)
        loss = {
            i: total - moocore.hypervolume(z[[j for j in alive if j != i]], ref=ref)
            for i in alive
            if i not in protected
        }
        alive.remove(min(loss, key=loss.get))
        protected = set(np.asarray(alive)[np.argmin(z[alive], axis=0)].tolist())
    return sorted(alive)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hv_truncation_keeps_what_one_at_a_time_removal_keeps(seed):
    rng = np.random.default_rng(seed)
    f1 = np.sort(rng.random(40))
    f = np.column_stack([f1, 1 - np.sqrt(f1)])  # a non-dominated convex front
    step = HypervolumeContribution().truncation_order(f, 15)
    assert sorted(step[np.isfinite(step)].tolist()) == list(range(15))
    assert np.flatnonzero(np.isinf(step)).tolist() == brute_force_greedy_survivors(f, 15)


def test_keep_reorders_only_the_rank_the_cut_falls_in():
    rng = np.random.default_rng(5)
    f = rng.random((60, 2))
    ranks = get_ranker("slice")(f)
    hv = HypervolumeContribution()
    plain = rank_with_diversity(ranks, f, hv)
    counts = np.bincount(ranks.astype(int))
    keep = int(counts[1] + counts[2] // 2)  # the cut falls inside front 2
    cut = rank_with_diversity(ranks, f, hv, keep=keep)
    other = ranks != 2
    np.testing.assert_array_equal(cut[other], plain[other])
    front = np.flatnonzero(ranks == 2)
    step = hv.truncation_order(f[front], int(counts[1] + counts[2] - keep))
    kept = front[np.isinf(step)]
    assert np.all(cut[kept][:, None] < cut[front[np.isfinite(step)]][None, :])
    assert (cut <= keep).sum() >= keep  # the kept members are exactly the best keep positions


def test_pbi_orders_a_niche_by_distance_along_plus_theta_across():
    niching = ReferenceDirectionNiching(n_partitions=1, theta=5.0)
    # directions (1, 0) and (0, 1); the points 0..2 all nearest (1, 0) after normalisation
    f = np.array([[1.0, 0.02], [0.6, 0.06], [0.9, 0.0], [0.0, 1.0]])
    d = niching(f, np.zeros(4, dtype=np.int64))
    z = (f - f.min(0)) / (f.max(0) - f.min(0))
    pbi = z[:3, 0] + 5.0 * z[:3, 1]  # along (1, 0) plus 5 x across
    assert list(np.argsort(-d[:3])) == list(np.argsort(pbi))
    with pytest.raises(ValueError, match="theta must be a float >= 0 or None; got -1"):
        ReferenceDirectionNiching(theta=-1)


def test_one_shot_hv_contribution_ignores_keep_as_general_v1_did():
    rng = np.random.default_rng(6)
    f = rng.random((50, 2))
    ranks = get_ranker("slice")(f)
    one_shot = HypervolumeContribution(greedy_truncation=False)
    np.testing.assert_array_equal(
        rank_with_diversity(ranks, f, one_shot, keep=20), rank_with_diversity(ranks, f, one_shot)
    )
    assert not np.array_equal(
        rank_with_diversity(ranks, f, HypervolumeContribution(), keep=20),
        rank_with_diversity(ranks, f, one_shot),
    )
    with pytest.raises(ValueError, match="greedy_truncation must be True or False; got 1"):
        HypervolumeContribution(greedy_truncation=1)
