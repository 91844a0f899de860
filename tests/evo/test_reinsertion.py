"""Reinsertion keeps island sizes and replaces the intended parents (reference: brute force)."""

from __future__ import annotations

import numpy as np
import pytest

from evo.reinsertion import (
    REINSERTIONS,
    apply_reinsertion,
    elitist_reinsertion,
    fitness_reinsertion,
    get_reinsertion,
    uniform_reinsertion,
)


def _replace(parents, offspring, slots, chosen):
    out = parents.copy()
    apply_reinsertion(slots, chosen, out, offspring)
    return out


def test_fitness_reinsertion_best_offspring_replace_worst_parents():
    rng = np.random.default_rng(0)
    n, n_off, n_ins = 25, 20, 16
    parent_ranks = rng.permutation(n).astype(float)  # distinct ranks: the answer is unique
    offspring_ranks = rng.permutation(n_off).astype(float)
    slots, chosen = fitness_reinsertion(parent_ranks, offspring_ranks, n_ins, rng)
    # brute force: the parents with the n_ins largest ranks, the offspring with the n_ins smallest
    worst_parents = {i for i in range(n) if parent_ranks[i] >= n - n_ins}
    best_offspring = {j for j in range(n_off) if offspring_ranks[j] < n_ins}
    assert set(slots.tolist()) == worst_parents
    assert set(chosen.tolist()) == best_offspring
    # the worst parent gets the best offspring
    assert parent_ranks[slots[0]] == n - 1 and offspring_ranks[chosen[0]] == 0
    parents = np.arange(n)[:, None] * np.ones((1, 3), dtype=int)
    offspring = 100 + np.arange(n_off)[:, None] * np.ones((1, 3), dtype=int)
    after = _replace(parents, offspring, slots, chosen)
    assert after.shape == parents.shape
    survivors = {int(v) for v in after[:, 0] if v < 100}
    assert survivors == set(range(n)) - worst_parents
    assert {int(v) - 100 for v in after[:, 0] if v >= 100} == best_offspring


def test_fitness_reinsertion_replaces_failed_parents_first_and_uses_no_randomness():
    parent_ranks = np.array([1.0, np.nan, 3.0, 2.0, np.nan])
    offspring_ranks = np.array([5.0, np.nan, 0.0])
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    slots, chosen = fitness_reinsertion(parent_ranks, offspring_ranks, 3, rng)
    assert set(slots[:2].tolist()) == {1, 4} and slots[2] == 2
    assert chosen.tolist() == [2, 0, 1]
    assert rng.bit_generator.state == state


def test_uniform_reinsertion_distinct_slots_elite_protected_and_roughly_uniform():
    n, n_off, n_ins, elitism = 10, 8, 6, 2
    parent_ranks = np.arange(n, dtype=float)  # parents 0 and 1 are the elite
    offspring_ranks = np.zeros(n_off)
    rng = np.random.default_rng(2)
    counts = np.zeros(n)
    trials = 2000
    for _ in range(trials):
        slots, chosen = uniform_reinsertion(parent_ranks, offspring_ranks, n_ins, rng, elitism)
        assert len(set(slots.tolist())) == n_ins and len(set(chosen.tolist())) == n_ins
        counts[slots] += 1
    assert counts[0] == 0 and counts[1] == 0
    # each of the 8 replaceable parents is replaced with probability 6/8
    freq = counts[2:] / trials
    assert np.all(np.abs(freq - 0.75) < 0.05)


def test_uniform_reinsertion_is_reproducible():
    pr, orr = np.zeros(12), np.zeros(9)
    a = uniform_reinsertion(pr, orr, 7, np.random.default_rng(5))
    b = uniform_reinsertion(pr, orr, 7, np.random.default_rng(5))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_fitness_reinsertion_with_elitism_never_replaces_the_best():
    parent_ranks = np.array([4.0, 0.0, 3.0, 1.0, 2.0])
    slots, _ = fitness_reinsertion(parent_ranks, np.zeros(3), 3, np.random.default_rng(0), 2)
    assert 1 not in slots and 3 not in slots


@pytest.mark.parametrize("policy", list(REINSERTIONS.values()))
def test_bad_counts_raise(policy):
    with pytest.raises(ValueError, match="n_insert"):
        policy(np.zeros(5), np.zeros(3), 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="elitism"):
        policy(np.zeros(5), np.zeros(4), 4, np.random.default_rng(0), 2)


def test_unknown_reinsertion_lists_valid_names():
    assert get_reinsertion("fitness") is fitness_reinsertion
    with pytest.raises(
        ValueError,
        match="unknown reinsertion .*; valid reinsertions are 'elitist', 'fitness', 'uniform'",
    ):
        get_reinsertion("plus")


def test_elitist_reinsertion_is_mu_plus_lambda_truncation():
    rng = np.random.default_rng(0)
    for trial in range(50):
        n, n_off = 8, int(rng.integers(2, 12))
        parents = rng.integers(0, 6, n).astype(float)
        offspring = rng.integers(0, 6, n_off).astype(float)
        n_insert = int(rng.integers(0, min(n_off, n) + 1))
        slots, chosen = elitist_reinsertion(parents, offspring, n_insert, rng)
        # brute force: the union sorted by (rank, parents before offspring, index), offspring
        # admitted only while fewer than n_insert have been
        union = [(r, 0, i) for i, r in enumerate(parents)] + [
            (r, 1, j) for j, r in enumerate(offspring)
        ]
        kept, n_kept_off = [], 0
        for _rank, is_off, i in sorted(union):
            if len(kept) == n:
                break
            if is_off and n_kept_off == n_insert:
                continue
            n_kept_off += is_off
            kept.append((is_off, i))
        expected_slots = sorted(set(range(n)) - {i for o, i in kept if not o})
        expected_chosen = sorted(i for o, i in kept if o)
        assert slots.tolist() == expected_slots, trial
        assert chosen.tolist() == expected_chosen, trial
    # elitism: the best parent survives even when every offspring is better
    slots, chosen = elitist_reinsertion(np.array([3.0, 5.0, 4.0]), np.zeros(3), 2, rng, 1)
    assert 0 not in slots and len(slots) == len(chosen) == 2
