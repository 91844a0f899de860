"""Structure optimisation: the chromosome also chooses the memberships of each partition (issue 15).

Nemes (2016) fixes five memberships per partition (172 consequents) by hand. With a
:class:`StructureSearch` the chromosome holds, per partition, one *count gene* choosing its
number of memberships ``K_p`` in ``[min_memberships, max_memberships]``, and
``max_memberships - 1`` *shape genes* of which the first ``K_p - 1`` are the partition's ``a``
(eq. 18; the rest are inactive, kept for the offspring). Layout of a chromosome of ``n``
partitions::

    [count_1, ..., count_n, a_1 (max - 1 genes), ..., a_n (max - 1 genes)]

A count gene ``g`` in [0, 65535] maps to ``K = min + floor(g * n_choices / 65536)``: every
count is reached by an equal share of the gene's values. The decoded chromosome is scored by
the generalising evaluation on the training set with that structure
(:meth:`~problems.quadrotor.scoring.generalising.SplitData.with_structure`), and the model's
complexity, its number of consequents, is an extra objective, so the front spans small to
large models; the final model is still the one with the lowest held-out error (complexity is
paid for only through that error: a model that overfits predicts the held-out blocks badly).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from evo.messages import shown
from problems.quadrotor.fuzzy.genes import GENE_MAX, check_genes
from problems.quadrotor.fuzzy.partitions import check_memberships
from problems.quadrotor.scoring.evaluation import WORST_OBJECTIVES, ChromosomeEvaluation
from problems.quadrotor.scoring.generalising import SplitData, evaluate_generalising

__all__ = ["COMPLEXITY_OBJECTIVE", "StructureSearch", "StructuredEvaluator"]

#: Name of the complexity objective (number of consequents), minimised.
COMPLEXITY_OBJECTIVE = "n_linear"


@dataclass(frozen=True)
class StructureSearch:
    """The range of memberships per partition the chromosome chooses from.

    Attributes:
        min_memberships: the smallest K (>= 2).
        max_memberships: the largest K (>= ``min_memberships``).
    """

    min_memberships: int = 2
    max_memberships: int = 7

    def __post_init__(self) -> None:
        for name in ("min_memberships", "max_memberships"):
            try:
                check_memberships(getattr(self, name))
            except ValueError:
                raise ValueError(
                    f"{name} must be an integer >= 2; got {shown(getattr(self, name))}"
                ) from None
        if self.max_memberships < self.min_memberships:
            raise ValueError(
                f"max_memberships ({self.max_memberships}) must be >= min_memberships "
                f"({self.min_memberships})"
            )

    @classmethod
    def parse(cls, text: str) -> StructureSearch:
        """From ``"MIN-MAX"`` (e.g. ``"2-7"``); ValueError naming the text otherwise."""
        parts = str(text).split("-")
        try:
            lo, hi = (int(p) for p in parts)
        except ValueError:
            raise ValueError(f"expected MIN-MAX memberships such as 2-7; got {text!r}") from None
        return cls(lo, hi)

    def spec(self) -> str:
        return f"{self.min_memberships}-{self.max_memberships}"

    def to_dict(self) -> dict[str, int]:
        return {"min_memberships": self.min_memberships, "max_memberships": self.max_memberships}

    @property
    def n_choices(self) -> int:
        return self.max_memberships - self.min_memberships + 1

    def n_genes(self, n_partitions: int) -> int:
        """Chromosome length: one count gene and ``max - 1`` shape genes per partition."""
        return n_partitions * self.max_memberships

    def counts(self, genes: np.ndarray, n_partitions: int) -> tuple[int, ...]:
        """The memberships of each partition chosen by the count genes of ``genes``."""
        g = np.asarray(genes[:n_partitions], dtype=np.int64)
        return tuple(int(k) for k in self.min_memberships + (g * self.n_choices >> 16))

    def count_gene(self, memberships: int) -> int:
        """The centre of the count-gene values that choose ``memberships``."""
        if not self.min_memberships <= memberships <= self.max_memberships:
            raise ValueError(
                f"memberships must lie in [{self.min_memberships}, {self.max_memberships}]; "
                f"got {memberships}"
            )
        j = memberships - self.min_memberships
        lo = -(-(j << 16) // self.n_choices)
        hi = -(-((j + 1) << 16) // self.n_choices) - 1
        return int(min((lo + hi) // 2, GENE_MAX))

    def decode(self, genes: np.ndarray, n_partitions: int) -> tuple[tuple[int, ...], np.ndarray]:
        """``(memberships per partition, the active shape genes)`` of a chromosome.

        Args:
            genes: ``(n_genes(n_partitions),)`` integers in [0, 65535].
            n_partitions: number of partitions.

        Returns:
            The structure and the ``(sum(K_p - 1),)`` genes of the fixed-structure evaluation.
        """
        genes = check_genes(genes, self.n_genes(n_partitions))
        ks = self.counts(genes, n_partitions)
        shapes = genes[n_partitions:].reshape(n_partitions, self.max_memberships - 1)
        return ks, np.concatenate([shapes[p, : k - 1] for p, k in enumerate(ks)])

    def encode(
        self, genes: np.ndarray, structure: tuple[int, ...], active: np.ndarray
    ) -> np.ndarray:
        """``genes`` with the active shape genes of ``structure`` replaced by ``active``
        (e.g. refined ones); the count genes and the inactive shape genes are kept."""
        n = len(structure)
        out = check_genes(genes, self.n_genes(n)).copy()
        shapes = out[n:].reshape(n, self.max_memberships - 1)
        pos = 0
        for p, k in enumerate(structure):
            shapes[p, : k - 1] = active[pos : pos + k - 1]
            pos += k - 1
        return out

    def chromosome(
        self, structure: tuple[int, ...], active: np.ndarray | None = None
    ) -> np.ndarray:
        """A chromosome choosing ``structure`` with shape genes ``active`` (default uniform)."""
        n = len(structure)
        genes = np.full(self.n_genes(n), GENE_MAX, dtype=np.int64)
        genes[:n] = [self.count_gene(k) for k in structure]
        if active is None:
            return genes
        return self.encode(genes, structure, np.asarray(active, dtype=np.int64))


class StructuredEvaluator:
    """Scores structure-search chromosomes by the generalising evaluation of their structure.

    Args:
        data: the split training set (any structure: only its data are used).
        search: the memberships range.
        cache_size: split data sets kept per structure (built in about a millisecond each).
    """

    def __init__(self, data: SplitData, search: StructureSearch, cache_size: int = 64) -> None:
        self.data = data
        self.search = search
        self.n_partitions = data.full.n_partitions
        self.cache_size = int(cache_size)
        self._cache: OrderedDict[tuple[int, ...], SplitData] = OrderedDict()

    @property
    def n_genes(self) -> int:
        return self.search.n_genes(self.n_partitions)

    def data_for(self, structure: tuple[int, ...]) -> SplitData:
        """The split training set with ``structure`` (least recently used ones dropped)."""
        hit = self._cache.get(structure)
        if hit is not None:
            self._cache.move_to_end(structure)
            return hit
        data = self.data.with_structure(structure)
        self._cache[structure] = data
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return data

    def resolve(self, genes: np.ndarray) -> tuple[SplitData, np.ndarray]:
        """``(the split data of the chromosome's structure, its fixed-structure genes)``."""
        structure, active = self.search.decode(genes, self.n_partitions)
        return self.data_for(structure), active

    def evaluate(self, genes: np.ndarray, **options) -> ChromosomeEvaluation:
        """Evaluate one chromosome; objectives are the generalising ones and the complexity.

        ``options`` are those of :func:`~problems.quadrotor.scoring.generalising.evaluate_generalising`.
        The returned ``genes`` are in the structure-search layout (refined shape genes written
        back into the active slots); ``breakpoints`` and ``c`` are those of the structure.
        """
        genes = check_genes(genes, self.n_genes)
        try:
            data, active = self.resolve(genes)
        except ValueError as exc:  # e.g. more consequents than equations
            worst = np.array([*WORST_OBJECTIVES, WORST_OBJECTIVES[0]])
            return ChromosomeEvaluation(
                worst, genes.copy(), str(exc), start_objectives=worst.copy()
            )
        ev = evaluate_generalising(active, data, **options)
        structure = data.structure
        n_linear = float(data.full.regression.n_linear)
        ev.objectives = np.append(ev.objectives, n_linear)
        ev.start_objectives = np.append(ev.start_objectives, n_linear)
        ev.genes = self.search.encode(genes, structure, ev.genes)
        return ev
