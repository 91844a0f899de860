"""Per-generation statistics and the final non-dominated set of a run.

Each generation the engine appends one row per island to the history: the generation, the
island, the run's cumulative ``evaluations`` (new unique genomes evaluated) and ``cache_hits``
(genomes answered from the cache, including duplicates within one generation), the cumulative
``wall_seconds``, ``best_<name>`` and ``median_<name>`` of every objective over the island's
individuals (failed evaluations, NaN, ignored; NaN when all failed), ``n_failed``,
``n_nondominated`` (individuals of the island that no other individual of the island dominates)
and, when constraint violations are given, ``n_infeasible`` (the statistics, the non-dominated
count and the hypervolume then concern the feasible individuals only) and, when a reference point is given, the island's ``hypervolume`` (Lebesgue measure, via
:func:`moocore.hypervolume`, of the points that strictly dominate the reference point).

All values are plain Python ints and floats, so the rows survive a JSON round trip exactly
(which the checkpoints rely on).
"""

from __future__ import annotations

from collections.abc import Sequence

import moocore
import numpy as np
import pandas as pd

from evo.constraints import feasible_mask
from evo.ranking import non_dominated

__all__ = ["hypervolume", "island_rows", "history_frame", "population_front"]


def hypervolume(points: np.ndarray, reference_point: np.ndarray) -> float:
    """Hypervolume of the ``(N, M)`` points (minimised) w.r.t. ``reference_point`` ``(M,)``.

    Only points strictly better than the reference in every objective contribute (rows with NaN
    never do); the empty set has hypervolume 0, and a contributing point with a ``-inf``
    objective gives ``inf`` (moocore 0.3.2 crashes on ``-inf`` with three or more objectives, so
    it is never called with one).
    """
    pts = np.asarray(points, dtype=np.float64)
    ref = np.asarray(reference_point, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        inside = np.all(pts < ref, axis=1)
    if not inside.any():
        return 0.0
    if np.isneginf(pts[inside]).any():
        return float("inf")
    return float(moocore.hypervolume(pts[inside], ref=ref))


def _column_min_median(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column minimum and median of ``(N, M)`` values ignoring NaN (NaN for all-NaN columns).

    Same values as ``np.nanmin`` / ``np.nanmedian`` (the median of an even count is the mean of
    the two middle values), without their masked-array overhead on small islands.
    """
    s = np.sort(values, axis=0)  # NaN sort last
    n = np.count_nonzero(~np.isnan(values), axis=0)
    cols = np.arange(values.shape[1])
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    with np.errstate(invalid="ignore"):
        median = np.where(n > 0, (s[lo, cols] + s[hi, cols]) / 2.0, np.nan)
    best = np.where(n > 0, s[0, cols], np.nan)
    return best, median


def island_rows(
    generation: int,
    objectives: np.ndarray,
    objective_names: Sequence[str],
    evaluations: int,
    cache_hits: int,
    wall_seconds: float,
    reference_point: np.ndarray | None = None,
    violations: np.ndarray | None = None,
) -> list[dict]:
    """History rows of one generation, one per island.

    Args:
        generation: the generation number (0 = the evaluated initial population).
        objectives: ``(n_islands, island_size, M)`` objective values.
        objective_names: M names (the columns are ``best_<name>`` and ``median_<name>``).
        evaluations, cache_hits, wall_seconds: the run's cumulative counters.
        reference_point: ``(M,)`` or None (then no ``hypervolume`` column).
        violations: ``(n_islands, island_size)`` constraint violations, or None (then no
            ``n_infeasible`` column and every individual counts).

    Returns:
        A list of ``n_islands`` dicts of plain Python scalars.
    """
    rows = []
    for i, obj in enumerate(np.asarray(objectives, dtype=np.float64)):
        n_failed = int(np.isnan(obj).any(axis=1).sum())
        if violations is not None:
            feasible = feasible_mask(obj, violations[i])
            n_infeasible = obj.shape[0] - n_failed - int(feasible.sum())
            obj = np.where(feasible[:, None], obj, np.nan)
        row: dict = {
            "generation": int(generation),
            "island": int(i),
            "evaluations": int(evaluations),
            "cache_hits": int(cache_hits),
            "wall_seconds": float(wall_seconds),
        }
        best, median = _column_min_median(obj)
        for k, name in enumerate(objective_names):
            row[f"best_{name}"] = float(best[k])
            row[f"median_{name}"] = float(median[k])
        row["n_failed"] = n_failed
        if violations is not None:
            row["n_infeasible"] = n_infeasible
        row["n_nondominated"] = int(non_dominated(obj).sum())
        if reference_point is not None:
            row["hypervolume"] = hypervolume(obj, reference_point)
        rows.append(row)
    return rows


def history_frame(rows: Sequence[dict], columns: Sequence[str] | None = None) -> pd.DataFrame:
    """The history rows as a DataFrame (an empty frame with ``columns`` when there are none)."""
    if not rows:
        return pd.DataFrame(columns=list(columns or []))
    return pd.DataFrame.from_records(list(rows))


def population_front(
    genes: np.ndarray, objectives: np.ndarray, violations: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The non-dominated set of a whole population, duplicates removed, in a deterministic order.

    Args:
        genes: ``(..., n_genes)`` phenotype genes (any leading shape, e.g. islands x size).
        objectives: ``(..., M)`` objectives with the same leading shape.
        violations: ``(...)`` constraint violations with the same leading shape, or None; only
            feasible individuals (violation 0) can be in the front (it is empty when none is).

    Returns:
        ``(front_genes (K, n_genes) int64, front_objectives (K, M) float64)``: individuals that no
        other dominates (failed and infeasible ones excluded), one per distinct gene vector, sorted by the
        objectives (first objective first), ties by the genes.
    """
    g = np.asarray(genes, dtype=np.int64)
    f = np.asarray(objectives, dtype=np.float64)
    g = g.reshape(-1, g.shape[-1])
    f = f.reshape(-1, f.shape[-1])
    if violations is not None:
        feasible = feasible_mask(f, np.asarray(violations, dtype=np.float64).reshape(-1))
        g, f = g[feasible], f[feasible]
    mask = non_dominated(f)
    g, f = g[mask], f[mask]
    if g.shape[0] == 0:
        return g, f
    _, first = np.unique(g, axis=0, return_index=True)
    g, f = g[first], f[first]
    keys = tuple(g[:, j] for j in range(g.shape[1] - 1, -1, -1)) + tuple(
        f[:, k] for k in range(f.shape[1] - 1, -1, -1)
    )
    order = np.lexsort(keys)
    return g[order], f[order]
