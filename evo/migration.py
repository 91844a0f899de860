"""Migration between islands: topology, emigrant selection and immigrant replacement.

Following pagmo's split (and the Sheffield GA toolbox's ``migrate``), a migration is planned in
three independent parts, each a small protocol with a registry:

* a :class:`Topology` says which island sends to which (a boolean adjacency matrix
  ``A[source, destination]``): complete net, ring (``i -> i + 1``), neighbourhood (both ring
  neighbours within distance k) or a user-defined adjacency list;
* an :class:`EmigrantSelection` picks which individuals of a source island leave (copies; the
  source keeps them): the best-ranked ones or uniformly at random;
* an :class:`ImmigrantReplacement` picks which residents of a destination island are overwritten:
  the worst-ranked ones or uniformly at random.

Each destination receives ``n_migrants`` immigrants in total (rate x island size, rounded, or a
count), split as evenly as possible over the islands that send to it; when the split is uneven,
the sources that send one extra are chosen at random. Every migration is simultaneous: all
emigrants are copied from the populations as they were before the migration, so the result does
not depend on the order of the islands. The plan is a set of index arrays that the engine applies
to every per-individual array (genomes, objectives, genes) at once, and that also forms the
migration log (generation, source, destination, genome, objectives).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from evo.ranking import best_first
from evo.registry import Registry

__all__ = [
    "Topology",
    "CompleteTopology",
    "RingTopology",
    "NeighbourhoodTopology",
    "AdjacencyTopology",
    "TOPOLOGIES",
    "get_topology",
    "EmigrantSelection",
    "best_emigrants",
    "uniform_emigrants",
    "EMIGRANT_SELECTIONS",
    "ImmigrantReplacement",
    "worst_residents",
    "uniform_residents",
    "IMMIGRANT_REPLACEMENTS",
    "MigrationPlan",
    "plan_migration",
    "apply_migration",
]


# --------------------------------------------------------------------------- topologies


@runtime_checkable
class Topology(Protocol):
    """Which islands send emigrants to which."""

    def adjacency(self, n_islands: int) -> np.ndarray:
        """A bool matrix ``(n_islands, n_islands)``; ``[s, d]`` is True when s sends to d."""
        ...


class CompleteTopology:
    """Every island sends to every other island (Sheffield ``migrate`` topology 0)."""

    def adjacency(self, n_islands: int) -> np.ndarray:
        return ~np.eye(n_islands, dtype=bool)


class RingTopology:
    """Island i sends to island (i + 1) mod n (a unidirectional ring)."""

    def adjacency(self, n_islands: int) -> np.ndarray:
        a = np.zeros((n_islands, n_islands), dtype=bool)
        if n_islands > 1:
            idx = np.arange(n_islands)
            a[idx, (idx + 1) % n_islands] = True
        return a


class NeighbourhoodTopology:
    """Islands within ring distance ``neighbours`` (both sides) exchange individuals.

    With ``neighbours=1`` this is the Sheffield ``migrate`` neighbourhood topology: island i sends
    to i - 1 and i + 1.
    """

    def __init__(self, neighbours: int = 1) -> None:
        if not isinstance(neighbours, int) or isinstance(neighbours, bool) or neighbours < 1:
            raise ValueError(f"neighbours must be an integer >= 1; got {neighbours!r}")
        self.neighbours = neighbours

    def adjacency(self, n_islands: int) -> np.ndarray:
        idx = np.arange(n_islands)
        dist = np.abs(idx[:, None] - idx[None, :])
        dist = np.minimum(dist, n_islands - dist)
        return (dist >= 1) & (dist <= self.neighbours)


class AdjacencyTopology:
    """A user-defined topology: ``adjacency[i]`` lists the islands that island i sends to."""

    def __init__(self, adjacency: Sequence[Sequence[int]]) -> None:
        self.lists = tuple(tuple(int(j) for j in row) for row in adjacency)

    def adjacency(self, n_islands: int) -> np.ndarray:
        if len(self.lists) != n_islands:
            raise ValueError(
                f"the adjacency list describes {len(self.lists)} islands; the run has {n_islands}"
            )
        a = np.zeros((n_islands, n_islands), dtype=bool)
        for i, row in enumerate(self.lists):
            for j in row:
                if not 0 <= j < n_islands or j == i:
                    raise ValueError(
                        f"adjacency[{i}] must list other island indices in [0, {n_islands}); got {row}"
                    )
                a[i, j] = True
        return a


#: Named topologies: factories taking ``neighbours`` (ignored by those that do not use it).
TOPOLOGIES: Registry = Registry("topology", "topologies")
TOPOLOGIES.register("complete", lambda neighbours=1: CompleteTopology())
TOPOLOGIES.register("ring", lambda neighbours=1: RingTopology())
TOPOLOGIES.register("neighbourhood", lambda neighbours=1: NeighbourhoodTopology(neighbours))


def get_topology(spec: str | Sequence[Sequence[int]] | Topology, neighbours: int = 1) -> Topology:
    """A topology from a name, an adjacency list or a Topology instance."""
    if isinstance(spec, str):
        return TOPOLOGIES.get(spec)(neighbours)
    if hasattr(spec, "adjacency") and callable(spec.adjacency):
        return spec
    return AdjacencyTopology(spec)


# --------------------------------------------------------------------------- policies


@runtime_checkable
class EmigrantSelection(Protocol):
    """Pick ``k`` distinct individuals of one island (given their ranks, lower better)."""

    def __call__(self, ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray: ...


@runtime_checkable
class ImmigrantReplacement(Protocol):
    """Pick ``k`` distinct residents of one island to overwrite (given their ranks)."""

    def __call__(self, ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray: ...


def best_emigrants(ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """The ``k`` best-ranked individuals (ties by index)."""
    return best_first(ranks)[:k]


def uniform_emigrants(ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` individuals drawn uniformly without replacement."""
    return rng.choice(len(ranks), size=k, replace=False)


def worst_residents(ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """The ``k`` worst-ranked residents (NaN first; among ties the highest index first)."""
    order = best_first(ranks)
    return order[::-1][:k] if k else order[:0]


def uniform_residents(ranks: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` residents drawn uniformly without replacement."""
    return rng.choice(len(ranks), size=k, replace=False)


EMIGRANT_SELECTIONS: Registry[EmigrantSelection] = Registry("emigrant selection")
EMIGRANT_SELECTIONS.register("best", best_emigrants)
EMIGRANT_SELECTIONS.register("uniform", uniform_emigrants)
IMMIGRANT_REPLACEMENTS: Registry[ImmigrantReplacement] = Registry("immigrant replacement")
IMMIGRANT_REPLACEMENTS.register("worst", worst_residents)
IMMIGRANT_REPLACEMENTS.register("uniform", uniform_residents)


def _policy(registry: Registry, spec):
    return spec if callable(spec) else registry.get(spec)


# --------------------------------------------------------------------------- planning


@dataclass(frozen=True)
class MigrationPlan:
    """Who moves where: row t copies ``(src_island[t], src_index[t])`` onto ``(dst_island[t], dst_index[t])``."""

    src_island: np.ndarray
    src_index: np.ndarray
    dst_island: np.ndarray
    dst_index: np.ndarray

    def __len__(self) -> int:
        return int(self.src_island.shape[0])


def _split_counts(n: int, sources: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Split n immigrants over the sources as evenly as possible; extras go to random sources."""
    s = len(sources)
    counts = np.full(s, n // s, dtype=np.int64)
    extra = n - counts.sum()
    if extra:
        counts[rng.choice(s, size=extra, replace=False)] += 1
    return counts


def plan_migration(
    ranks: np.ndarray,
    adjacency: np.ndarray,
    n_migrants: int,
    rng: np.random.Generator,
    emigrants: str | EmigrantSelection = "best",
    immigrants: str | ImmigrantReplacement = "worst",
) -> MigrationPlan:
    """Plan one simultaneous migration.

    Args:
        ranks: ``(n_islands, island_size)`` rank of each individual within its island (lower better).
        adjacency: ``(n_islands, n_islands)`` bool, ``[s, d]`` True when s sends to d.
        n_migrants: immigrants per destination island (0 <= n_migrants < island_size).
        rng: the migration random stream.
        emigrants, immigrants: policy names (or callables following the protocols).

    Returns:
        A :class:`MigrationPlan`; destinations with no incoming edge receive nobody.
    """
    ranks = np.asarray(ranks, dtype=float)
    n_islands, size = ranks.shape
    adjacency = np.asarray(adjacency, dtype=bool)
    if adjacency.shape != (n_islands, n_islands):
        raise ValueError(
            f"adjacency must have shape ({n_islands}, {n_islands}); got {adjacency.shape}"
        )
    if np.any(np.diag(adjacency)):
        raise ValueError("adjacency must not connect an island to itself (a True diagonal entry)")
    if not 0 <= n_migrants < size:
        raise ValueError(f"n_migrants must be in [0, island_size={size}); got {n_migrants}")
    select = _policy(EMIGRANT_SELECTIONS, emigrants)
    replace = _policy(IMMIGRANT_REPLACEMENTS, immigrants)
    src_i, src_j, dst_i, dst_j = [], [], [], []
    if n_migrants > 0:
        for d in range(n_islands):
            sources = np.flatnonzero(adjacency[:, d])
            if sources.size == 0:
                continue
            counts = _split_counts(n_migrants, sources, rng)
            slots = np.asarray(replace(ranks[d], n_migrants, rng), dtype=np.int64)
            pos = 0
            for s, c in zip(sources, counts, strict=True):
                if c == 0:
                    continue
                chosen = np.asarray(select(ranks[s], int(c), rng), dtype=np.int64)
                src_i.append(np.full(c, s, dtype=np.int64))
                src_j.append(chosen)
                dst_i.append(np.full(c, d, dtype=np.int64))
                dst_j.append(slots[pos : pos + c])
                pos += c
    if not src_i:
        empty = np.zeros(0, dtype=np.int64)
        return MigrationPlan(empty, empty, empty, empty)
    return MigrationPlan(
        np.concatenate(src_i), np.concatenate(src_j), np.concatenate(dst_i), np.concatenate(dst_j)
    )


def apply_migration(plan: MigrationPlan, *arrays: np.ndarray) -> None:
    """Apply a plan in place to arrays shaped ``(n_islands, island_size, ...)`` (simultaneously)."""
    for a in arrays:
        moved = a[plan.src_island, plan.src_index].copy()
        a[plan.dst_island, plan.dst_index] = moved
