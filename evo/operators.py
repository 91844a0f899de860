"""Variation operators on binary chromosomes: crossover and mutation.

Every operator is a pure function of its input array and the ``numpy.random.Generator`` it is
given: it returns a new array of the same shape and dtype (``bool`` or a 0/1 integer type such as
``uint8``) and never modifies its input. All work is vectorised over the population.

Crossover, ``f(parents (n, L), rate, rng) -> (n, L)``
    Rows are paired in order, (0, 1), (2, 3), ...; each pair recombines with probability ``rate``
    (the paper's crossover rate 0.8, Nemes 2016 section 6 of the method notes), otherwise both
    parents are copied; an odd last row is copied unchanged. The two children of a pair are
    complementary: at every locus one child takes parent A's bit and the other parent B's.

    ``"single-point"`` (Sheffield ``xovsp``): one cut ``c`` uniform in ``{1, ..., L-1}``; the
        children are ``A[:c] + B[c:]`` and ``B[:c] + A[c:]``.
    ``"two-point"`` (``xovdp``): two distinct cuts ``a < b`` uniform in ``{1, ..., L-1}``; the
        segment ``[a, b)`` is exchanged (``L == 2`` has one cut: single-point; ``L == 1``: copies).
    ``"uniform"`` (``xovsh``-like): every locus is exchanged independently with probability 1/2.

Mutation, ``f(genomes (n, L), rng, **params) -> (n, L)``
    ``"paper"``: the paper's operator, "4 % of the individuals with 1 % of their bits flipped".
        Counts use *stochastic rounding*: ``x`` becomes ``floor(x)`` or ``floor(x) + 1``, the
        latter with probability ``x - floor(x)``, so the expectation is exactly ``x`` and the
        count is never off by one or more. ``k = sround(individual_rate * n)`` distinct
        individuals are chosen uniformly; each flips ``max(1, sround(bit_rate * L))`` distinct
        bits chosen uniformly (at least one, so a chosen individual always changes; the mean is
        then slightly above ``bit_rate * L`` only when ``bit_rate * L < 1``).
    ``"per-bit"``: the classic operator; every bit flips independently with probability ``rate``
        (default ``1 / L``).

The registries also hold ``"sbx"`` crossover and ``"polynomial"`` mutation, which act on the
decoded integer genes instead of the bits (:mod:`evo.real_coded`; :func:`acts_on` tells which).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from evo.messages import shown
from evo.real_coded import polynomial_mutation, sbx_crossover
from evo.registry import Registry

__all__ = [
    "Crossover",
    "Mutation",
    "CROSSOVERS",
    "MUTATIONS",
    "get_crossover",
    "get_mutation",
    "acts_on",
    "single_point_crossover",
    "two_point_crossover",
    "uniform_crossover",
    "paper_mutation",
    "per_bit_mutation",
]


@runtime_checkable
class Crossover(Protocol):
    """``crossover(parents (n, L), rate, rng) -> offspring (n, L)``, same dtype, a new array."""

    def __call__(
        self, parents: np.ndarray, rate: float, rng: np.random.Generator
    ) -> np.ndarray: ...


@runtime_checkable
class Mutation(Protocol):
    """``mutation(genomes (n, L), rng, **params) -> mutated (n, L)``, same dtype, a new array."""

    def __call__(self, genomes: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


# ----------------------------------------------------------------------------------------------
# validation


def _check_bits_array(name: str, arr: np.ndarray) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != 2:
        raise ValueError(f"{name} must have shape (n_individuals, n_bits); got shape {a.shape}")
    if a.dtype != bool:
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"{name} must be a bool or 0/1 integer array; got dtype {a.dtype}")
        if a.size and (a.min() < 0 or a.max() > 1):
            raise ValueError(
                f"{name} must hold only 0/1 bits; got values in [{a.min()}, {a.max()}]"
            )
    return a


def _check_rate(name: str, rate: float) -> float:
    if (
        isinstance(rate, bool)
        or not isinstance(rate, int | float | np.integer | np.floating)
        or not 0.0 <= float(rate) <= 1.0
    ):
        raise ValueError(f"{name} must be a float in [0, 1]; got {shown(rate)}")
    return float(rate)


def _check_rng(rng: np.random.Generator) -> None:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator; got {type(rng).__name__}")


def _stochastic_round(x: np.ndarray | float, rng: np.random.Generator) -> np.ndarray:
    """``floor(x) + Bernoulli(x - floor(x))``: integer counts with expectation exactly ``x``."""
    x = np.asarray(x, dtype=np.float64)
    base = np.floor(x)
    return (base + (rng.random(x.shape) < x - base)).astype(np.int64)


# ----------------------------------------------------------------------------------------------
# crossover


def _pairs(parents: np.ndarray, rate: float, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """Which of the ``n // 2`` pairs recombine (one uniform draw per pair)."""
    n_pairs = parents.shape[0] // 2
    return rng.random(n_pairs) < rate, n_pairs


def _exchange(parents: np.ndarray, swap: np.ndarray, n_pairs: int) -> np.ndarray:
    """Children of pairs (2p, 2p+1): exchange the loci where ``swap[p]`` (n_pairs, L) is True."""
    out = parents.copy()
    a = parents[0 : 2 * n_pairs : 2]
    b = parents[1 : 2 * n_pairs : 2]
    out[0 : 2 * n_pairs : 2] = np.where(swap, b, a)
    out[1 : 2 * n_pairs : 2] = np.where(swap, a, b)
    return out


def single_point_crossover(
    parents: np.ndarray, rate: float, rng: np.random.Generator
) -> np.ndarray:
    """Single-point crossover of consecutive pairs (Sheffield ``xovsp``).

    Args:
        parents: ``(n, L)`` bits (bool or 0/1 integers); rows (0, 1), (2, 3), ... are pairs.
        rate: probability in [0, 1] that a pair recombines.
        rng: the generator (one uniform per pair, then one cut per pair).

    Returns:
        ``(n, L)`` offspring, same dtype; a pair that does not recombine, and an odd last row,
        are copied.
    """
    p = _check_bits_array("parents", parents)
    rate = _check_rate("rate", rate)
    _check_rng(rng)
    do, n_pairs = _pairs(p, rate, rng)
    length = p.shape[1]
    if length < 2:
        return p.copy()
    cut = rng.integers(1, length, size=n_pairs)
    swap = (np.arange(length) >= cut[:, None]) & do[:, None]
    return _exchange(p, swap, n_pairs)


def two_point_crossover(parents: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Two-point crossover of consecutive pairs (Sheffield ``xovdp``): a middle segment swaps.

    Args:
        parents: ``(n, L)`` bits; rows (0, 1), (2, 3), ... are pairs.
        rate: probability in [0, 1] that a pair recombines.
        rng: the generator.

    Returns:
        ``(n, L)`` offspring, same dtype. The cuts ``a < b`` are distinct and uniform over
        ``{1, ..., L-1}``, the exchanged loci ``[a, b)``; ``L == 2`` falls back to the only
        single cut, ``L == 1`` copies.
    """
    p = _check_bits_array("parents", parents)
    rate = _check_rate("rate", rate)
    _check_rng(rng)
    do, n_pairs = _pairs(p, rate, rng)
    length = p.shape[1]
    if length < 2:
        return p.copy()
    if length == 2:
        lo = np.ones(n_pairs, dtype=np.int64)
        hi = np.full(n_pairs, 2, dtype=np.int64)
    else:
        first = rng.integers(1, length, size=n_pairs)
        second = rng.integers(1, length - 1, size=n_pairs)
        second += second >= first  # uniform over {1..L-1} \ {first}
        lo, hi = np.minimum(first, second), np.maximum(first, second)
    loci = np.arange(length)
    swap = (loci >= lo[:, None]) & (loci < hi[:, None]) & do[:, None]
    return _exchange(p, swap, n_pairs)


def uniform_crossover(parents: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Uniform crossover of consecutive pairs: each locus exchanged with probability 1/2.

    Args:
        parents: ``(n, L)`` bits; rows (0, 1), (2, 3), ... are pairs.
        rate: probability in [0, 1] that a pair recombines.
        rng: the generator.

    Returns:
        ``(n, L)`` offspring, same dtype.
    """
    p = _check_bits_array("parents", parents)
    rate = _check_rate("rate", rate)
    _check_rng(rng)
    do, n_pairs = _pairs(p, rate, rng)
    swap = (rng.random((n_pairs, p.shape[1])) < 0.5) & do[:, None]
    return _exchange(p, swap, n_pairs)


# ----------------------------------------------------------------------------------------------
# mutation


def _flip(genomes: np.ndarray, mask: np.ndarray) -> np.ndarray:
    if genomes.dtype == bool:
        return genomes ^ mask
    return genomes ^ mask.astype(genomes.dtype)


def paper_mutation(
    genomes: np.ndarray,
    rng: np.random.Generator,
    individual_rate: float = 0.04,
    bit_rate: float = 0.01,
) -> np.ndarray:
    """The paper's mutation: a fraction of individuals, a fraction of their bits flipped.

    ``k = sround(individual_rate * n)`` distinct individuals are chosen uniformly, where
    ``sround`` is stochastic rounding (``floor(x) + Bernoulli(x - floor(x))``, expectation ``x``);
    each chosen individual flips ``max(1, sround(bit_rate * L))`` distinct uniformly chosen bits.

    Args:
        genomes: ``(n, L)`` bits (bool or 0/1 integers).
        rng: the generator.
        individual_rate: expected fraction of individuals mutated, in [0, 1] (paper: 0.04).
        bit_rate: expected fraction of a chosen individual's bits flipped, in [0, 1] (paper: 0.01).

    Returns:
        ``(n, L)`` mutated copy, same dtype.
    """
    g = _check_bits_array("genomes", genomes)
    _check_rng(rng)
    individual_rate = _check_rate("individual_rate", individual_rate)
    bit_rate = _check_rate("bit_rate", bit_rate)
    n, length = g.shape
    if n == 0 or length == 0:
        return g.copy()
    k = int(_stochastic_round(individual_rate * n, rng))
    chosen = rng.choice(n, size=k, replace=False)
    n_bits = np.maximum(1, _stochastic_round(np.full(k, bit_rate * length), rng))
    # distinct loci per chosen individual: the n_bits smallest of L random keys
    order = np.argsort(rng.random((k, length)), axis=1)
    pick = np.arange(length) < n_bits[:, None]
    mask = np.zeros((n, length), dtype=bool)
    rows = np.broadcast_to(chosen[:, None], (k, length))
    mask[rows[pick], order[pick]] = True
    return _flip(g, mask)


def per_bit_mutation(
    genomes: np.ndarray, rng: np.random.Generator, rate: float | None = None
) -> np.ndarray:
    """Classic mutation: every bit flips independently with probability ``rate``.

    Args:
        genomes: ``(n, L)`` bits (bool or 0/1 integers).
        rng: the generator.
        rate: per-bit flip probability in [0, 1]; None means ``1 / L``.

    Returns:
        ``(n, L)`` mutated copy, same dtype.
    """
    g = _check_bits_array("genomes", genomes)
    _check_rng(rng)
    n, length = g.shape
    if length == 0:
        return g.copy()
    rate = 1.0 / length if rate is None else _check_rate("rate", rate)
    return _flip(g, rng.random((n, length)) < rate)


# ----------------------------------------------------------------------------------------------
# registries

CROSSOVERS: Registry[Callable[..., np.ndarray]] = Registry("crossover")
CROSSOVERS.register("single-point", single_point_crossover)
CROSSOVERS.register("two-point", two_point_crossover)
CROSSOVERS.register("uniform", uniform_crossover)
CROSSOVERS.register("sbx", sbx_crossover)

MUTATIONS: Registry[Callable[..., np.ndarray]] = Registry("mutation")
MUTATIONS.register("paper", paper_mutation)
MUTATIONS.register("per-bit", per_bit_mutation)
MUTATIONS.register("polynomial", polynomial_mutation)


def acts_on(operator: Callable[..., np.ndarray]) -> str:
    """``"genes"`` for an operator on decoded integer genes (:mod:`evo.real_coded`), else ``"bits"``."""
    return getattr(operator, "acts_on", "bits")


def get_crossover(name: str) -> Callable[..., np.ndarray]:
    """The crossover registered as ``name`` (unknown names list the valid ones)."""
    return CROSSOVERS.get(name)


def get_mutation(name: str) -> Callable[..., np.ndarray]:
    """The mutation registered as ``name`` (unknown names list the valid ones)."""
    return MUTATIONS.get(name)
