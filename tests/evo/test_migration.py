"""Migration: topologies against hand-written adjacency, plans move the intended individuals."""

from __future__ import annotations

import numpy as np
import pytest

from evo.migration import (
    AdjacencyTopology,
    apply_migration,
    get_topology,
    plan_migration,
)


def _matrix(n, edges):
    a = np.zeros((n, n), dtype=bool)
    for s, d in edges:
        a[s, d] = True
    return a


def test_topologies_match_hand_written_adjacency():
    n = 5
    complete = _matrix(n, [(s, d) for s in range(n) for d in range(n) if s != d])
    ring = _matrix(n, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0)])
    neigh1 = _matrix(n, [(s, (s + 1) % n) for s in range(n)] + [(s, (s - 1) % n) for s in range(n)])
    assert np.array_equal(get_topology("complete").adjacency(n), complete)
    assert np.array_equal(get_topology("ring").adjacency(n), ring)
    assert np.array_equal(get_topology("neighbourhood", 1).adjacency(n), neigh1)
    assert np.array_equal(get_topology("neighbourhood", 2).adjacency(n), complete)
    user = get_topology([[1], [2], []])
    assert isinstance(user, AdjacencyTopology)
    assert np.array_equal(user.adjacency(3), _matrix(3, [(0, 1), (1, 2)]))
    with pytest.raises(
        ValueError, match="unknown topology 'star'; valid topologies are 'complete'"
    ):
        get_topology("star")
    with pytest.raises(ValueError, match="describes 3 islands"):
        user.adjacency(4)


def _population(n_islands, size, rng):
    ranks = np.stack([rng.permutation(size).astype(float) for _ in range(n_islands)])
    ident = np.stack(
        [np.arange(size) + 1000 * i for i in range(n_islands)]
    )  # individual id = 1000 * island + index
    return ranks, ident


def test_complete_best_to_worst_moves_the_intended_individuals():
    rng = np.random.default_rng(0)
    n_islands, size, k = 5, 25, 5
    ranks, ident = _population(n_islands, size, rng)
    adj = get_topology("complete").adjacency(n_islands)
    plan = plan_migration(ranks, adj, k, np.random.default_rng(1), "best", "worst")
    assert len(plan) == n_islands * k
    for d in range(n_islands):
        rows = plan.dst_island == d
        # exactly k immigrants, onto the k worst residents, each slot once
        worst = set(np.flatnonzero(ranks[d] >= size - k).tolist())
        assert set(plan.dst_index[rows].tolist()) == worst
        sources = plan.src_island[rows]
        assert d not in sources
        counts = np.bincount(sources, minlength=n_islands)
        # 5 immigrants over 4 sources: one sends 2, the others 1
        assert sorted(counts[np.arange(n_islands) != d].tolist()) == [1, 1, 1, 2]
        for s in np.unique(sources):
            c = counts[s]
            best = set(np.flatnonzero(ranks[s] < c).tolist())
            assert set(plan.src_index[rows & (plan.src_island == s)].tolist()) == best
    after = ident.copy()
    apply_migration(plan, after)
    assert after.shape == ident.shape
    for d in range(n_islands):
        kept = ranks[d] < size - k
        assert np.array_equal(after[d, kept], ident[d, kept])
        incoming = after[d, ~kept]
        assert np.all(incoming // 1000 != d)
        assert len(set(incoming.tolist())) == k


def test_migration_is_simultaneous_on_a_two_island_ring():
    ranks = np.array([[0.0, 1.0, 2.0], [2.0, 0.0, 1.0]])
    values = np.array([[10, 11, 12], [20, 21, 22]])
    genomes = np.stack([values, values + 100], axis=-1)  # a trailing axis moves too
    plan = plan_migration(ranks, get_topology("ring").adjacency(2), 1, np.random.default_rng(0))
    apply_migration(plan, values, genomes)
    # island 0's best (10) replaces island 1's worst (20); island 1's best (21) replaces 12:
    # both copies are taken before either island is changed
    assert values.tolist() == [[10, 11, 21], [10, 21, 22]]
    assert genomes[..., 1].tolist() == [[110, 111, 121], [110, 121, 122]]


def test_user_topology_leaves_islands_without_sources_unchanged():
    rng = np.random.default_rng(3)
    ranks, ident = _population(3, 6, rng)
    adj = AdjacencyTopology([[1], [2], []]).adjacency(3)
    plan = plan_migration(ranks, adj, 2, rng, "uniform", "uniform")
    assert set(plan.dst_island.tolist()) == {1, 2}
    assert np.all(plan.src_island == plan.dst_island - 1)
    for d in (1, 2):
        rows = plan.dst_island == d
        assert len(set(plan.dst_index[rows].tolist())) == 2
        assert len(set(plan.src_index[rows].tolist())) == 2
    after = ident.copy()
    apply_migration(plan, after)
    assert np.array_equal(after[0], ident[0])


def test_uniform_policies_are_reproducible_and_zero_migrants_is_a_no_op():
    ranks = np.zeros((4, 10))
    adj = get_topology("complete").adjacency(4)
    a = plan_migration(ranks, adj, 3, np.random.default_rng(7), "uniform", "uniform")
    b = plan_migration(ranks, adj, 3, np.random.default_rng(7), "uniform", "uniform")
    assert np.array_equal(a.src_index, b.src_index) and np.array_equal(a.dst_index, b.dst_index)
    assert len(plan_migration(ranks, adj, 0, np.random.default_rng(7))) == 0


def test_failed_residents_are_replaced_first():
    ranks = np.array([[0.0, 1.0, 2.0, 3.0], [0.0, np.nan, 1.0, 2.0]])
    plan = plan_migration(ranks, get_topology("ring").adjacency(2), 1, np.random.default_rng(0))
    assert plan.dst_index[plan.dst_island == 1].tolist() == [1]


def test_bad_plans_raise():
    ranks = np.zeros((3, 4))
    with pytest.raises(ValueError, match="adjacency must have shape"):
        plan_migration(ranks, np.zeros((2, 2), bool), 1, np.random.default_rng(0))
    complete = ~np.eye(3, dtype=bool)
    with pytest.raises(ValueError, match="itself"):
        plan_migration(ranks, np.ones((3, 3), bool), 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_migrants"):
        plan_migration(ranks, complete, 4, np.random.default_rng(0))
    with pytest.raises(
        ValueError, match="unknown emigrant selection 'elite'; valid emigrant selections are"
    ):
        plan_migration(ranks, complete, 1, np.random.default_rng(0), "elite")
