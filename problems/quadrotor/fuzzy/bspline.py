"""B-spline fuzzy partitions: memberships, x-derivatives and knot derivatives (de Boor).

A B-spline partition of order ``k`` (degree ``k - 1``; 2 triangles, 3 quadratic, 4 cubic) on the
normalised input ``x`` in [0, 1] uses the same knot vector as the Zadeh partition of
:mod:`problems.quadrotor.fuzzy.partitions`, ``B = (0, b_1, ..., b_{K-2}, 1)`` with the interior breakpoints
``b`` made from the chromosome's numbers ``a`` (eq. 18), so a chromosome keeps its meaning. The
ends are clamped (``k``-fold), the full knot vector is::

    t = (0, ..., 0, b_1, ..., b_{K-2}, 1, ..., 1)       (k zeros, k ones)

and the ``K + k - 2`` memberships are the B-splines ``N_i`` of order ``k`` on ``t`` (Cox-de Boor)::

    N_i^1(x) = 1 if t_i <= x < t_{i+1} else 0
    N_i^p(x) = a_i^p N_i^{p-1}(x) + (1 - a_{i+1}^p) N_{i+1}^{p-1}(x),
    a_i^p = (x - t_i) / (t_{i+p-1} - t_i)     (0 where the knots coincide)

(``p`` the order). They are non-negative and sum to one on [0, 1] (a fuzzy partition, Brown and
Harris 1994), and order ``k`` is ``C^{k-2}`` at simple knots: cubic memberships have
continuous first and second derivatives, so ``dD/dq`` (the Christoffel terms) is continuous.
Order 2 with ``K`` knots gives ``K`` triangles, the count of the Zadeh partition.

The x-derivative is de Boor's ``dN_i^p/dx = (p - 1) (N_i^{p-1} / (t_{i+p-1} - t_i) -
N_{i+1}^{p-1} / (t_{i+p} - t_{i+1}))``. Both recursions are differentiated in forward mode with
respect to every knot (``d a_i^p / d t_i = (a_i^p - 1) / h``, ``d a_i^p / d t_{i+p-1} = -a_i^p /
h``, ``h = t_{i+p-1} - t_i``), which gives the knot derivatives of the memberships and of their
x-derivatives in closed form; those of the interior knots ``b`` are returned. Inputs are clamped
to [0, 1] (constant memberships outside, zero x-derivatives), and ``x = 1`` belongs to the last
non-empty interval, as in :mod:`problems.quadrotor.fuzzy.partitions`. The module needs
nothing of the package (a leaf of the import graph).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

__all__ = ["ORDERS", "check_order", "n_memberships", "full_knots", "bspline_partition"]

#: The supported orders: triangles, quadratic and cubic B-splines.
ORDERS = (2, 3, 4)


def check_order(order: int) -> int:
    """``order`` as an int; ValueError unless one of :data:`ORDERS`."""
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order not in ORDERS:
        raise ValueError(
            f"B-spline order must be one of {', '.join(map(str, ORDERS))}; got {order!r}"
        )
    return int(order)


def n_memberships(knot_count: int, order: int) -> int:
    """Memberships of an order-``order`` partition on ``knot_count`` knots ``(0, b, 1)``."""
    return int(knot_count) + check_order(order) - 2


def full_knots(b: np.ndarray, order: int) -> np.ndarray:
    """The clamped knot vector ``(0 x order, b, 1 x order)``, shape ``(K - 2 + 2 order,)``.

    Raises:
        ValueError: ``b`` is not 1-D, or not non-decreasing in [0, 1] (NaN included).
    """
    k = check_order(order)
    arr = np.asarray(b, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"b must have shape (K-2,); got shape {arr.shape}")
    t = np.concatenate([np.zeros(k), arr, np.ones(k)])
    if not (np.diff(t) >= 0).all():  # NaN compares False
        raise ValueError(f"b must be non-decreasing, finite and in [0, 1]; got {arr.tolist()!r}")
    return t


def _ratio(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``num / den`` and ``1 / den`` with 0 where ``den == 0`` (coincident knots)."""
    pos = den > 0
    inv = np.where(pos, 1.0 / np.where(pos, den, 1.0), 0.0)
    return num * inv, inv


def _add_knot_term(
    arr: np.ndarray, offset: int, column: Callable[[int], np.ndarray], k: int, sign: float
) -> None:
    """``arr[:, i, t - k] += sign * column(i)`` for ``t = i + offset`` an interior knot.

    ``arr`` is ``(N, m, n_b)``: derivatives with respect to the interior knots ``t_k ..
    t_{k+n_b-1}`` only (those of the clamped ends are never needed); each interior knot is
    touched by at most one B-spline ``i`` per offset, so only those columns are computed.
    """
    m = arr.shape[1]
    for col in range(arr.shape[2]):
        i = k + col - offset
        if 0 <= i < m:
            if sign > 0:
                arr[:, i, col] += column(i)
            else:
                arr[:, i, col] -= column(i)


def bspline_partition(
    x: np.ndarray, b: np.ndarray, order: int, knot_derivatives: bool = True
) -> tuple[np.ndarray, ...]:
    """Memberships of an order-``order`` B-spline partition and their derivatives.

    Args:
        x: ``(N,)`` normalised inputs (clamped to [0, 1]).
        b: ``(K-2,)`` non-decreasing interior knots in [0, 1].
        order: 2, 3 or 4.
        knot_derivatives: also return the derivatives with respect to ``b``.

    Returns:
        ``(mu, dmu)``, each ``(N, M)`` with ``M = K + order - 2`` memberships: the memberships
        and ``d mu / dx``; with ``knot_derivatives`` also ``(mu_b, dmu_b)``, each
        ``(N, M, K-2)``: ``d mu_i / d b_j`` and ``d (d mu_i / dx) / d b_j``.
    """
    k = check_order(order)
    t = full_knots(b, k)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"x must have shape (N,); got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x must be finite")
    n_t = t.shape[0]
    n_b = n_t - 2 * k  # interior knots
    N = x.shape[0]
    xc = np.clip(x, 0.0, 1.0)
    inside = (x > 0.0) & (x < 1.0)
    # the interval t_j <= x < t_{j+1}; x = 1 in the last non-empty one (index n_t - k - 1)
    j = np.clip(np.searchsorted(t, xc, side="right") - 1, k - 1, n_t - k - 1)
    V = np.zeros((N, n_t - 1))  # order 1: the indicator of the interval
    V[np.arange(N), j] = 1.0
    # forward-mode derivatives with respect to the interior knots (order 1: none)
    with_b = knot_derivatives and n_b > 0
    Vt = np.zeros((N, n_t - 1, n_b)) if with_b else None
    dV = dVt = None
    for p in range(2, k + 1):  # raise the order: V holds the order p - 1 B-splines
        m = n_t - p  # number of order-p B-splines
        lo, hi = t[:m], t[p - 1 : p - 1 + m]  # a_i^p = (x - t_i) / (t_{i+p-1} - t_i)
        lo1, hi1 = t[1 : m + 1], t[p : p + m]  # a_{i+1}^p
        a, inv = _ratio(xc[:, None] - lo, hi - lo)
        a1, inv1 = _ratio(xc[:, None] - lo1, hi1 - lo1)
        left, right = V[:, :m], V[:, 1 : m + 1]
        if p == k:  # the x-derivative from the order k - 1 B-splines (de Boor)
            dV = (p - 1) * (left * inv - right * inv1)
            if with_b:
                dVt = (p - 1) * (Vt[:, :m] * inv[:, None] - Vt[:, 1 : m + 1] * inv1[:, None])

                # d(1/h)/dt_lo = 1/h^2, d(1/h)/dt_hi = -1/h^2
                def li2(i, v=left, h=inv, p=p):  # (p - 1) v h^2, column i
                    return (p - 1) * v[:, i] * h[i] ** 2

                ri2 = partial(li2, v=right, h=inv1)
                _add_knot_term(dVt, 0, li2, k, 1.0)
                _add_knot_term(dVt, p - 1, li2, k, -1.0)
                _add_knot_term(dVt, 1, ri2, k, -1.0)
                _add_knot_term(dVt, p, ri2, k, 1.0)
        if with_b:
            newt = a[:, :, None] * Vt[:, :m] + (1.0 - a1)[:, :, None] * Vt[:, 1 : m + 1]

            # d a / d t_lo = (a - 1) / h, d a / d t_hi = -a / h (and the same for a_{i+1})
            def lo_term(i, v=left, r=a, h=inv):  # v (r - 1) h, column i
                return v[:, i] * (r[:, i] - 1.0) * h[i]

            def hi_term(i, v=left, r=a, h=inv):
                return v[:, i] * r[:, i] * h[i]

            _add_knot_term(newt, 0, lo_term, k, 1.0)
            _add_knot_term(newt, p - 1, hi_term, k, -1.0)
            _add_knot_term(newt, 1, partial(lo_term, v=right, r=a1, h=inv1), k, -1.0)
            _add_knot_term(newt, p, partial(hi_term, v=right, r=a1, h=inv1), k, 1.0)
            Vt = newt
        V = a * left + (1.0 - a1) * right
    dV = np.where(inside[:, None], dV, 0.0)
    if not knot_derivatives:
        return V, dV
    M = V.shape[1]
    if not with_b:  # no interior knot
        return V, dV, np.zeros((N, M, 0)), np.zeros((N, M, 0))
    # clamped inputs: no x-derivative
    dVt = np.where(inside[:, None, None], dVt, 0.0)
    return V, dV, Vt, dVt
