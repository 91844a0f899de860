"""Reinsertion of offspring into an island (the Sheffield GA toolbox ``reins`` semantics).

With a generation gap GGAP, an island of N parents produces ``n_offspring = round(GGAP * N)``
offspring; ``n_insert = round(insertion_rate * n_offspring)`` of them enter the island, each
replacing one parent, so the island keeps its size N.

* ``"fitness"``: the ``n_insert`` best offspring (ranked among the offspring) replace the
  ``n_insert`` worst parents (ranked among the parents). This is ``reins(..., [SUBPOP 1], ...)``.
* ``"uniform"``: ``n_insert`` offspring drawn uniformly replace ``n_insert`` parents drawn
  uniformly (``reins`` with selection 0).
* ``"elitist"``: (mu + lambda) truncation, the survival of NSGA-II (Deb et al. 2002): parents
  and offspring are ranked *together* and the best N of the union survive, at most
  ``n_insert`` of them offspring (all of them when ``insertion_rate`` is 1). It is marked
  ``joint_ranking = True``: the engine then passes ranks computed over the union (parents
  first), split into the parents' and the offspring's part, and with a diversity measure
  configured those ranks are (rank, diversity) positions, so truncation inside the last
  admitted rank keeps the most isolated individuals. The number of replacements varies: it is
  the number of surviving offspring.

Optional elitism protects the ``elitism`` best parents from replacement (off by default, as in
the paper). Ranks are lower-is-better with NaN worst; ties are broken by index, so the fitness
policy draws no random numbers.

A policy returns index arrays ``(parent_slots, offspring_chosen)`` rather than new arrays, so the
engine can apply the same replacement to genomes, objectives and decoded genes.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from evo.ranking import best_first
from evo.registry import Registry

__all__ = [
    "Reinsertion",
    "fitness_reinsertion",
    "uniform_reinsertion",
    "elitist_reinsertion",
    "REINSERTIONS",
    "get_reinsertion",
    "apply_reinsertion",
]


@runtime_checkable
class Reinsertion(Protocol):
    """Choose which parents are replaced by which offspring.

    Args:
        parent_ranks: ``(N,)`` ranks of the parents within the island (lower better, NaN worst).
        offspring_ranks: ``(n_offspring,)`` ranks of the offspring among themselves.
        n_insert: how many offspring enter (<= n_offspring, <= N - elitism).
        rng: the island's random stream.
        elitism: number of best parents that must survive.

    Returns:
        ``(parent_slots, offspring_chosen)``, two distinct-valued int arrays of equal length
        (n_insert, or at most n_insert for a policy marked ``joint_ranking``): parent
        ``parent_slots[t]`` is replaced by offspring ``offspring_chosen[t]``.
    """

    def __call__(
        self,
        parent_ranks: np.ndarray,
        offspring_ranks: np.ndarray,
        n_insert: int,
        rng: np.random.Generator,
        elitism: int = 0,
    ) -> tuple[np.ndarray, np.ndarray]: ...


def _check(parent_ranks, offspring_ranks, n_insert, elitism) -> None:
    n, n_off = len(parent_ranks), len(offspring_ranks)
    if not 0 <= n_insert <= n_off:
        raise ValueError(f"n_insert must be in [0, n_offspring={n_off}]; got {n_insert}")
    if not 0 <= elitism < n or n_insert > n - elitism:
        raise ValueError(
            f"n_insert={n_insert} offspring cannot replace parents of an island of {n} "
            f"with elitism={elitism}"
        )


def fitness_reinsertion(
    parent_ranks: np.ndarray,
    offspring_ranks: np.ndarray,
    n_insert: int,
    rng: np.random.Generator,
    elitism: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The best offspring replace the worst parents (worst parent gets the best offspring).

    Because ``n_insert <= N - elitism``, the ``elitism`` best parents are never among the worst
    ``n_insert``, so elitism needs no special case here.
    """
    _check(parent_ranks, offspring_ranks, n_insert, elitism)
    if n_insert == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    parents_worst_first = best_first(parent_ranks)[::-1]
    offspring_best_first = best_first(offspring_ranks)
    return parents_worst_first[:n_insert].astype(np.int64), offspring_best_first[:n_insert].astype(
        np.int64
    )


def uniform_reinsertion(
    parent_ranks: np.ndarray,
    offspring_ranks: np.ndarray,
    n_insert: int,
    rng: np.random.Generator,
    elitism: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Uniformly drawn offspring replace uniformly drawn parents (the elite excluded)."""
    _check(parent_ranks, offspring_ranks, n_insert, elitism)
    candidates = best_first(parent_ranks)[elitism:] if elitism else np.arange(len(parent_ranks))
    slots = rng.choice(candidates, size=n_insert, replace=False)
    chosen = rng.choice(len(offspring_ranks), size=n_insert, replace=False)
    return slots.astype(np.int64), chosen.astype(np.int64)


def elitist_reinsertion(
    parent_ranks: np.ndarray,
    offspring_ranks: np.ndarray,
    n_insert: int,
    rng: np.random.Generator,
    elitism: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """(mu + lambda) truncation: the best N of parents and offspring survive.

    The ranks must be comparable across the two arrays (ranked over the union, which the engine
    does for a policy marked ``joint_ranking``). Ties go to parents, then to lower indices; the
    ``elitism`` best parents always survive and at most ``n_insert`` offspring enter.
    """
    _check(parent_ranks, offspring_ranks, n_insert, elitism)
    n = len(parent_ranks)
    combined = np.concatenate(
        [np.asarray(parent_ranks, dtype=float), np.asarray(offspring_ranks, dtype=float)]
    )
    if elitism:
        combined[best_first(parent_ranks)[:elitism]] = -np.inf
    order = best_first(combined)
    is_offspring = order >= n
    admitted = ~is_offspring | (np.cumsum(is_offspring) <= n_insert)
    survivors = order[admitted][:n]
    kept = np.zeros(n, dtype=bool)
    kept[survivors[survivors < n]] = True
    slots = np.flatnonzero(~kept).astype(np.int64)
    chosen = (np.sort(survivors[survivors >= n]) - n).astype(np.int64)
    return slots, chosen


elitist_reinsertion.joint_ranking = True

REINSERTIONS: Registry[Reinsertion] = Registry("reinsertion", "reinsertions")
REINSERTIONS.register("fitness", fitness_reinsertion)
REINSERTIONS.register("uniform", uniform_reinsertion)
REINSERTIONS.register("elitist", elitist_reinsertion)


def get_reinsertion(name: str) -> Reinsertion:
    """The registered reinsertion policy ``name`` (unknown names list the valid ones)."""
    return REINSERTIONS.get(name)


def apply_reinsertion(
    slots: np.ndarray, chosen: np.ndarray, parents: np.ndarray, offspring: np.ndarray
) -> None:
    """In place: ``parents[slots] = offspring[chosen]`` (any trailing shape)."""
    parents[slots] = offspring[chosen]
