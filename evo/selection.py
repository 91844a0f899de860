"""Parent selection: which individuals of an island reproduce.

A selection maps a selection fitness ``(N,)`` (higher is better, non-negative; usually the linear
ranking fitness of :func:`evo.ranking.linear_ranking`) to ``n_select`` indices into the
population, drawing only from the generator it is given. The paper (Nemes 2016, section 6 of the
method notes) uses stochastic universal sampling on linear-ranking fitness with pressure 1.5.

``"sus"`` (Baker 1987, the Sheffield GA toolbox ``sus``)
    Individual i owns the interval ``[C_{i-1}, C_i)`` of the cumulative fitness ``C``; one uniform
    offset ``u`` in ``[0, 1)`` places ``n_select`` equally spaced pointers
    ``(u + k) * C_N / n_select``, ``k = 0 .. n_select - 1``. Individual i is therefore selected
    either ``floor(e_i)`` or ``ceil(e_i)`` times, ``e_i = n_select * f_i / sum(f)`` its expected
    number of copies (minimum spread), and exactly ``e_i`` times on average. As in the toolbox
    the indices are returned in random order, so consecutive pairs for crossover are not biased
    towards neighbours in the population.
``"tournament"``
    Each pick draws ``size`` individuals uniformly with replacement and keeps the fittest (the
    first drawn among equals).
``"roulette"``
    Independent fitness-proportional draws (the toolbox ``rws``); higher variance than SUS.

All selections return int64 indices ``(n_select,)``. Zero-fitness individuals are never chosen
by SUS or roulette.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from evo.registry import Registry

__all__ = [
    "Selection",
    "SELECTIONS",
    "get_selection",
    "stochastic_universal_sampling",
    "tournament_selection",
    "roulette_selection",
]


@runtime_checkable
class Selection(Protocol):
    """``selection(fitness (N,), n_select, rng, **params) -> (n_select,) int64 indices``."""

    def __call__(
        self, fitness: np.ndarray, n_select: int, rng: np.random.Generator
    ) -> np.ndarray: ...


def _check_fitness(fitness: np.ndarray, positive_sum: bool) -> np.ndarray:
    f = np.asarray(fitness, dtype=np.float64)
    if f.ndim != 1 or f.shape[0] == 0:
        raise ValueError(
            f"fitness must have shape (n_individuals,) with n_individuals >= 1; got shape {f.shape}"
        )
    bad = ~np.isfinite(f) | (f < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"fitness must hold finite non-negative values; got fitness[{i}] = {float(f[i])!r} "
            f"({int(bad.sum())} invalid entries)"
        )
    if positive_sum and not f.sum() > 0:
        raise ValueError("fitness must have a positive sum; got all zeros")
    return f


def _check_n_select(n_select: int) -> int:
    if isinstance(n_select, bool) or not isinstance(n_select, int | np.integer) or n_select < 0:
        raise ValueError(f"n_select must be an integer >= 0; got {n_select!r}")
    return int(n_select)


def _check_rng(rng: np.random.Generator) -> None:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator; got {type(rng).__name__}")


def stochastic_universal_sampling(
    fitness: np.ndarray, n_select: int, rng: np.random.Generator
) -> np.ndarray:
    """Stochastic universal sampling (Baker 1987), indices in random order.

    Args:
        fitness: ``(N,)`` finite non-negative selection fitness with a positive sum.
        n_select: number of indices to draw (>= 0).
        rng: the generator (one uniform offset and one permutation are drawn from it).

    Returns:
        int64 ``(n_select,)`` indices into ``fitness``; individual i appears ``floor(e_i)`` or
        ``ceil(e_i)`` times with ``e_i = n_select * fitness[i] / fitness.sum()``.

    Raises:
        ValueError: naming ``fitness``, ``n_select`` or ``rng`` when one is invalid.
    """
    f = _check_fitness(fitness, positive_sum=True)
    n = _check_n_select(n_select)
    _check_rng(rng)
    cumulative = np.cumsum(f)
    total = cumulative[-1]
    pointers = (rng.random() + np.arange(n)) * (total / max(n, 1))
    idx = np.searchsorted(cumulative, pointers, side="right")
    # rounding can push the last pointer onto C_N: it belongs to the last positive-fitness slot
    last_positive = int(np.flatnonzero(f > 0)[-1])
    np.minimum(idx, last_positive, out=idx)
    return rng.permutation(idx).astype(np.int64, copy=False)


def tournament_selection(
    fitness: np.ndarray, n_select: int, rng: np.random.Generator, size: int = 2
) -> np.ndarray:
    """Tournament selection: the fittest of ``size`` uniform draws, ``n_select`` times.

    Args:
        fitness: ``(N,)`` finite non-negative selection fitness.
        n_select: number of indices to draw (>= 0).
        rng: the generator.
        size: tournament size (>= 1); draws are with replacement.

    Returns:
        int64 ``(n_select,)`` indices.
    """
    f = _check_fitness(fitness, positive_sum=False)
    n = _check_n_select(n_select)
    _check_rng(rng)
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 1:
        raise ValueError(f"size must be an integer >= 1; got {size!r}")
    candidates = rng.integers(0, f.shape[0], size=(n, int(size)))
    winner = np.argmax(f[candidates], axis=1)  # argmax keeps the first among equals
    return candidates[np.arange(n), winner].astype(np.int64, copy=False)


def roulette_selection(fitness: np.ndarray, n_select: int, rng: np.random.Generator) -> np.ndarray:
    """Roulette-wheel selection: ``n_select`` independent fitness-proportional draws.

    Args:
        fitness: ``(N,)`` finite non-negative selection fitness with a positive sum.
        n_select: number of indices to draw (>= 0).
        rng: the generator.

    Returns:
        int64 ``(n_select,)`` indices.
    """
    f = _check_fitness(fitness, positive_sum=True)
    n = _check_n_select(n_select)
    _check_rng(rng)
    cumulative = np.cumsum(f)
    idx = np.searchsorted(cumulative, rng.random(n) * cumulative[-1], side="right")
    np.minimum(idx, int(np.flatnonzero(f > 0)[-1]), out=idx)
    return idx.astype(np.int64, copy=False)


SELECTIONS: Registry[Callable[..., np.ndarray]] = Registry("selection")
SELECTIONS.register("sus", stochastic_universal_sampling)
SELECTIONS.register("tournament", tournament_selection)
SELECTIONS.register("roulette", roulette_selection)


def get_selection(name: str) -> Callable[..., np.ndarray]:
    """The selection registered as ``name`` in :data:`SELECTIONS`.

    Raises:
        ValueError: if ``name`` is unknown (the message lists the valid names).
    """
    return SELECTIONS.get(name)
