"""True Pareto fronts of the standard suite, computed locally (pymoo downloads some of them).

:func:`true_front` returns a dense sample of the front of a pymoo test problem, by name and
number of objectives, from its analytic description (NumPy only, no pymoo):

* ZDT1 and ZDT4 ``f2 = 1 - sqrt(f1)``, ZDT2 ``f2 = 1 - f1^2``, ZDT3 (five pieces,
  :data:`problems.benchmarks.zdt.ZDT3_FRONT_INTERVALS`), ZDT6 ``f2 = 1 - f1^2`` for
  ``f1 >= 0.2807753191`` (the smallest ``1 - exp(-4 x) sin^6(6 pi x)``), on ``f1`` grids;
* DTLZ1 and C1-DTLZ1 the simplex ``sum f = 1/2`` (C1's constraint cuts off no front point);
  DTLZ2-4 the unit sphere's positive orthant; both on Das-Dennis grids (:func:`evo.diversity.das_dennis`);
* DTLZ7 (3 objectives): ``f3 = 2 (3 - sum_i f_i / 2 (1 + sin(3 pi f_i)))`` on an
  ``(f1, f2)`` grid, dominated points removed (four disconnected pieces);
* C2-DTLZ2: the sphere's points satisfying its constraint (radius 0.4 at 3 objectives, 0.5
  above, 0.2 at 2); C3-DTLZ4: the sphere's directions ``u`` scaled by
  ``1 / sqrt(1 - 3/4 max_i u_i^2)`` onto the constraint boundary (Jain and Deb 2014);
* BNH: the Pareto set ``x2 = min(x1, 3)``, ``x1`` in ``[0, 5]`` (Binh and Korn 1997);
* TNK: the boundary ``x1^2 + x2^2 = 1 + 0.1 cos(16 atan(x1 / x2))`` of the first constraint
  (in polar form), kept where the second holds and nothing dominates it (Tanaka et al. 1995);
* OSY: the five segments of its Pareto set (Osyczka and Kundu 1995, as given by Deb 2001,
  *Multi-Objective Optimization using Evolutionary Algorithms*, section 8.2), dominated
  points removed.

:func:`reference_point` is the front's nadir plus 10 % of its range (1.1 times the nadir for
fronts whose ideal point is 0), and :func:`true_hypervolume` the front's hypervolume: in closed
form where there is one (the simplex and the sphere, any number of objectives), else the
moocore hypervolume of the dense sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import moocore
import numpy as np

from evo.diversity import das_dennis
from evo.history import hypervolume
from problems.benchmarks.zdt import ZDT3_FRONT_INTERVALS

__all__ = [
    "FRONTS",
    "true_front",
    "reference_point",
    "true_hypervolume",
    "ZDT6_F1_MIN",
]

#: The smallest f1 of ZDT6: ``1 - exp(-4 x) sin^6(6 pi x)`` at its minimum over [0, 1].
ZDT6_F1_MIN = 0.2807753191


def _non_dominated(f: np.ndarray) -> np.ndarray:
    return f[moocore.is_nondominated(f)]


def _simplex(n_obj: int, resolution: int) -> np.ndarray:
    return das_dennis(resolution, n_obj)


def _sphere(n_obj: int, resolution: int) -> np.ndarray:
    w = _simplex(n_obj, resolution)
    return w / np.linalg.norm(w, axis=1, keepdims=True)


def _grid_partitions(n_obj: int, resolution: int) -> int:
    """Das-Dennis divisions giving about ``resolution`` points for ``n_obj`` objectives."""
    h = 1
    while math.comb(h + n_obj, n_obj - 1) <= resolution:
        h += 1
    return h


def _zdt(h: Callable[[np.ndarray], np.ndarray], low: float = 0.0):
    def front(n_obj: int, resolution: int) -> np.ndarray:
        f1 = np.linspace(low, 1.0, resolution)
        return np.column_stack([f1, h(f1)])

    return front


def _zdt3(n_obj: int, resolution: int) -> np.ndarray:
    f1 = np.concatenate([np.linspace(a, b, resolution // 5) for a, b in ZDT3_FRONT_INTERVALS])
    return np.column_stack([f1, 1.0 - np.sqrt(f1) - f1 * np.sin(10.0 * np.pi * f1)])


def _dtlz1(n_obj: int, resolution: int) -> np.ndarray:
    return 0.5 * _simplex(n_obj, _grid_partitions(n_obj, resolution))


def _dtlz_sphere(n_obj: int, resolution: int) -> np.ndarray:
    return _sphere(n_obj, _grid_partitions(n_obj, resolution))


def _dtlz7(n_obj: int, resolution: int) -> np.ndarray:
    # a grid 100 times as dense as asked: most of it is dominated
    side = np.linspace(0.0, 1.0, max(int(round((100 * resolution) ** (1.0 / (n_obj - 1)))), 2))
    grid = np.stack(np.meshgrid(*[side] * (n_obj - 1), indexing="ij"), -1).reshape(-1, n_obj - 1)
    last = 2.0 * (n_obj - (grid / 2.0 * (1.0 + np.sin(3.0 * np.pi * grid))).sum(axis=1))
    return _non_dominated(np.column_stack([grid, last]))


def c2_constraint(f: np.ndarray, radius: float) -> np.ndarray:
    """C2-DTLZ2's constraint ``g(f) <= 0`` (Jain and Deb 2014, eq. (8)), ``(N,)``."""
    m = f.shape[1]
    squares = (f * f).sum(axis=1)
    corners = ((f - 1.0) ** 2 + squares[:, None] - f * f).min(axis=1) - radius**2
    centre = ((f - 1.0 / math.sqrt(m)) ** 2).sum(axis=1) - radius**2
    return np.minimum(corners, centre)


def _c2dtlz2(n_obj: int, resolution: int) -> np.ndarray:
    radius = 0.2 if n_obj == 2 else 0.4 if n_obj == 3 else 0.5
    # the feasible caps cover a small part of the sphere: sample it 40 times as densely
    f = _sphere(n_obj, _grid_partitions(n_obj, 40 * resolution))
    return f[c2_constraint(f, radius) <= 0]


def _c3dtlz4(n_obj: int, resolution: int) -> np.ndarray:
    u = _sphere(n_obj, _grid_partitions(n_obj, resolution))
    return _non_dominated(u / np.sqrt(1.0 - 0.75 * (u * u).max(axis=1))[:, None])


def _bnh(n_obj: int, resolution: int) -> np.ndarray:
    x1 = np.linspace(0.0, 5.0, resolution)
    x2 = np.minimum(x1, 3.0)
    return np.column_stack([4 * x1**2 + 4 * x2**2, (x1 - 5) ** 2 + (x2 - 5) ** 2])


def tnk_constraints(x: np.ndarray) -> np.ndarray:
    """TNK's two constraints as ``g <= 0`` ``(N, 2)`` of ``x`` ``(N, 2)``."""
    x1, x2 = x[:, 0], x[:, 1]
    g1 = -(x1**2 + x2**2 - 1.0 - 0.1 * np.cos(16.0 * np.arctan(x1 / x2)))
    g2 = 2.0 * ((x1 - 0.5) ** 2 + (x2 - 0.5) ** 2) - 1.0
    return np.column_stack([g1, g2])


def _tnk(n_obj: int, resolution: int) -> np.ndarray:
    # x1 = r sin(phi), x2 = r cos(phi), phi = atan(x1 / x2): g1 = 0 at r^2 = 1 + 0.1 cos(16 phi)
    phi = np.linspace(0.0, np.pi / 2, 20 * resolution)[1:]
    r = np.sqrt(1.0 + 0.1 * np.cos(16.0 * phi))
    x = np.column_stack([r * np.sin(phi), r * np.cos(phi)])
    x = x[tnk_constraints(x)[:, 1] <= 0]
    return _non_dominated(x)  # the objectives are x itself


def osy_objectives(x: np.ndarray) -> np.ndarray:
    """OSY's two objectives ``(N, 2)`` of ``x`` ``(N, 6)``."""
    f1 = -(
        25 * (x[:, 0] - 2) ** 2
        + (x[:, 1] - 2) ** 2
        + (x[:, 2] - 1) ** 2
        + (x[:, 3] - 4) ** 2
        + (x[:, 4] - 1) ** 2
    )
    return np.column_stack([f1, (x * x).sum(axis=1)])


def osy_pareto_set(resolution: int) -> np.ndarray:
    """Points ``(N, 6)`` of OSY's five Pareto-set segments (x4 = x6 = 0 on all of them)."""
    t = np.linspace(0.0, 1.0, resolution)
    zero, one = np.zeros_like(t), np.ones_like(t)
    segments = [
        (5 * one, one, 1 + 4 * t, zero, 5 * one, zero),  # AB: x3 in [1, 5], x5 = 5
        (5 * one, one, 1 + 4 * t, zero, one, zero),  # BC: x3 in [1, 5], x5 = 1
        (4.056 + 0.944 * t, (4.056 + 0.944 * t - 2) / 3, one, zero, one, zero),  # CD
        (zero, 2 * one, 1 + 2.732 * t, zero, one, zero),  # DE: x3 in [1, 3.732]
        (t, 2 - t, one, zero, one, zero),  # EF: x1 in [0, 1], x2 = 2 - x1
    ]
    return np.concatenate([np.column_stack(s) for s in segments])


def _osy(n_obj: int, resolution: int) -> np.ndarray:
    return _non_dominated(osy_objectives(osy_pareto_set(resolution)))


#: name -> ``front(n_obj, resolution) -> (n, M)``; ``resolution`` is about the number of points.
FRONTS: dict[str, Callable[[int, int], np.ndarray]] = {
    "zdt1": _zdt(lambda f1: 1.0 - np.sqrt(f1)),
    "zdt2": _zdt(lambda f1: 1.0 - f1**2),
    "zdt3": _zdt3,
    "zdt4": _zdt(lambda f1: 1.0 - np.sqrt(f1)),
    "zdt6": _zdt(lambda f1: 1.0 - f1**2, ZDT6_F1_MIN),
    "dtlz1": _dtlz1,
    "dtlz2": _dtlz_sphere,
    "dtlz3": _dtlz_sphere,
    "dtlz4": _dtlz_sphere,
    "dtlz7": _dtlz7,
    "c1dtlz1": _dtlz1,
    "c2dtlz2": _c2dtlz2,
    "c3dtlz4": _c3dtlz4,
    "bnh": _bnh,
    "tnk": _tnk,
    "osy": _osy,
}

_BI_OBJECTIVE = ("zdt1", "zdt2", "zdt3", "zdt4", "zdt6", "bnh", "tnk", "osy")


def true_front(name: str, n_obj: int = 2, resolution: int = 5000) -> np.ndarray:
    """A dense sample ``(n, M)`` of the Pareto front of pymoo's problem ``name``.

    Args:
        name: a key of :data:`FRONTS` (pymoo's problem names).
        n_obj: number of objectives (2 for the ZDT problems, BNH, TNK and OSY; DTLZ7 needs 3
            or more).
        resolution: about how many points (more for the constrained caps of C2-DTLZ2).

    Raises:
        ValueError: an unknown name, or a number of objectives the problem does not have.
    """
    if name not in FRONTS:
        raise ValueError(f"no true front for {name!r}; known problems are {sorted(FRONTS)}")
    if name in _BI_OBJECTIVE and n_obj != 2:
        raise ValueError(f"{name} has 2 objectives; got n_obj={n_obj}")
    if n_obj < 2 or (name == "dtlz7" and n_obj < 3):
        raise ValueError(f"{name} needs n_obj >= {3 if name == 'dtlz7' else 2}; got {n_obj}")
    return FRONTS[name](n_obj, resolution)


def reference_point(front: np.ndarray) -> np.ndarray:
    """``nadir + 0.1 (nadir - ideal)`` of ``front`` ``(n, M)``: 1.1 x the nadir when ideal = 0."""
    f = np.asarray(front, dtype=np.float64)
    ideal, nadir = f.min(axis=0), f.max(axis=0)
    return nadir + 0.1 * (nadir - ideal)


def true_hypervolume(name: str, n_obj: int, reference: np.ndarray, front: np.ndarray) -> float:
    """Hypervolume of the true front of ``name`` for ``reference`` ``(M,)``.

    Closed forms, for a reference point with every coordinate at least the front's nadir:
    DTLZ1 and C1-DTLZ1 ``prod r - (1/2)^M / M!`` (the box minus the simplex's corner), DTLZ2-4
    ``prod r - pi^(M/2) / Gamma(M/2 + 1) / 2^M`` (the box minus the unit ball's orthant). Other
    problems: the exact hypervolume of ``front``, the dense sample (:func:`true_front`).
    """
    r = np.asarray(reference, dtype=np.float64)
    box = float(np.prod(r))
    if name in ("dtlz1", "c1dtlz1") and np.all(r >= 0.5):
        return box - 0.5**n_obj / math.factorial(n_obj)
    if name in ("dtlz2", "dtlz3", "dtlz4") and np.all(r >= 1.0):
        return box - math.pi ** (n_obj / 2) / math.gamma(n_obj / 2 + 1) / 2**n_obj
    return hypervolume(np.asarray(front, dtype=np.float64), r)
