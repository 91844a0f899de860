"""Constraint handling by feasibility first (Deb 2000), for every ranker and diversity.

A problem may report, per genome, a constraint violation ``v >= 0`` (``0`` = feasible; by
convention the sum of the amounts by which each constraint ``g_k(x) <= 0`` is exceeded,
normalised so that the constraints are comparable). Individuals are then compared by Deb's
three rules (K. Deb, "An efficient constraint handling method for genetic algorithms",
*Computer Methods in Applied Mechanics and Engineering* 186, 2000, section 3.1), which is also
pymoo's constraint domination:

1. a feasible individual beats every infeasible one;
2. of two infeasible individuals the one with the smaller violation wins (equal ones tie);
3. feasible individuals are compared as without constraints: the configured ranker, refined by
   the configured diversity, computed over the feasible individuals only (so infeasible ones
   neither dominate nor crowd them).

:func:`feasibility_first_ranks` turns this into one lower-is-better rank ``(N,)``, so every
consumer of ranks (selection fitness, reinsertion, migration) applies it unchanged. A failed
evaluation (NaN objectives or a NaN violation) ranks after every infeasible individual (NaN,
which every consumer treats as worst). Without any positive violation the ranks are exactly the
unconstrained ones, so an unconstrained problem runs bit-identically.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["feasibility_first_ranks", "feasible_mask", "check_violation"]


def _min_positions(values: np.ndarray) -> np.ndarray:
    """1-based positions in increasing order, equal values sharing the smallest ("min" ranks)."""
    return np.searchsorted(np.sort(values), values, side="left") + 1.0


def check_violation(violation: np.ndarray, n: int, owner: str) -> np.ndarray:
    """``violation`` as float64 ``(n,)``, refusing a wrong shape or a negative value.

    NaN is allowed (the evaluation counts as failed), so is ``+inf`` (as infeasible as can be).

    Raises:
        ValueError: naming ``owner``, the shape or the first negative value.
    """
    v = np.asarray(violation, dtype=np.float64)
    if v.shape != (n,):
        raise ValueError(
            f"{owner} returned constraint violations of shape {v.shape}; expected ({n},)"
        )
    negative = v < 0
    if negative.any():
        j = int(np.flatnonzero(negative)[0])
        raise ValueError(
            f"{owner} returned the constraint violation {float(v[j])} for genome {j}; "
            "violations are >= 0 (0 = feasible)"
        )
    return v


def feasible_mask(objectives: np.ndarray, violation: np.ndarray | None) -> np.ndarray:
    """``(N,)`` True where the evaluation succeeded (no NaN) and the violation is 0 (or None)."""
    f = np.asarray(objectives, dtype=np.float64)
    ok = ~np.isnan(f).any(axis=1)
    if violation is None:
        return ok
    return ok & (np.asarray(violation, dtype=np.float64) == 0)


def feasibility_first_ranks(
    objectives: np.ndarray,
    violation: np.ndarray | None,
    rank_feasible: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """Ranks ``(N,)`` by Deb's feasibility rules (module docstring); lower is better.

    Args:
        objectives: ``(N, M)`` objectives, minimised; NaN rows are failed evaluations.
        violation: ``(N,)`` constraint violations ``>= 0`` (NaN: failed), or None (no constraints).
        rank_feasible: the unconstrained ranking, ``(K, M) -> (K,)`` lower is better (e.g. a
            ranker refined by a diversity); called on the feasible rows only.

    Returns:
        float64 ``(N,)``. When no violation is positive, ``rank_feasible(objectives)`` itself.
        Otherwise 1-based positions: feasible rows ``1 .. K`` in the order of
        ``rank_feasible`` (ties share the smaller position), then infeasible rows
        ``K + 1 ...`` by increasing violation (ties share), failed rows NaN.
    """
    f = np.asarray(objectives, dtype=np.float64)
    if violation is None:
        return rank_feasible(f)
    v = np.asarray(violation, dtype=np.float64)
    if not np.any(v > 0):  # NaN compares False: failures alone keep the unconstrained ranks
        return rank_feasible(f)
    failed = np.isnan(f).any(axis=1) | np.isnan(v)
    infeasible = ~failed & (v > 0)
    feasible = ~failed & ~infeasible
    out = np.full(f.shape[0], np.nan)
    n_feasible = int(feasible.sum())
    if n_feasible:
        inner = np.asarray(rank_feasible(f[feasible]), dtype=np.float64)
        # a NaN rank would only come from a ranker bug; it is put last rather than spread
        out[feasible] = _min_positions(np.where(np.isnan(inner), np.inf, inner))
    if infeasible.any():
        out[infeasible] = n_feasible + _min_positions(v[infeasible])
    return out
