"""Reinsertion of offspring into an island (the Sheffield GA toolbox ``reins`` semantics).

With a generation gap GGAP, an island of N parents produces ``n_offspring = round(GGAP * N)``
offspring; ``n_insert = round(insertion_rate * n_offspring)`` of them enter the island, each
replacing one parent, so the island keeps its size N.

* ``"fitness"``: the ``n_insert`` best offspring (ranked among the offspring) replace the
  ``n_insert`` worst parents (ranked among the parents). This is ``reins(..., [SUBPOP 1], ...)``.
* ``"uniform"``: ``n_insert`` offspring drawn uniformly replace ``n_insert`` parents drawn
  uniformly (``reins`` with selection 0).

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

__all__ = [
    "Reinsertion",
    "fitness_reinsertion",
    "uniform_reinsertion",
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
        ``(parent_slots, offspring_chosen)``, two distinct-valued int arrays of length n_insert:
        parent ``parent_slots[t]`` is replaced by offspring ``offspring_chosen[t]``.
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


REINSERTIONS: dict[str, Reinsertion] = {
    "fitness": fitness_reinsertion,
    "uniform": uniform_reinsertion,
}


def get_reinsertion(name: str) -> Reinsertion:
    """The registered reinsertion policy ``name``."""
    if name not in REINSERTIONS:
        raise ValueError(f"reinsertion must be one of {sorted(REINSERTIONS)}; got {name!r}")
    return REINSERTIONS[name]


def apply_reinsertion(
    slots: np.ndarray, chosen: np.ndarray, parents: np.ndarray, offspring: np.ndarray
) -> None:
    """In place: ``parents[slots] = offspring[chosen]`` (any trailing shape)."""
    parents[slots] = offspring[chosen]
