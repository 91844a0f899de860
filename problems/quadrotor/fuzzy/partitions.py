"""Zadeh-type fuzzy partitions and first-order TSK systems (Nemes 2016, eqs. 9-18 and 21).

A partition of ``K`` membership functions on the normalised input ``x`` in [0, 1] is fixed by
``K - 2`` interior breakpoints ``0 <= b_1 <= ... <= b_{K-2} <= 1`` made from ``K - 1``
non-negative numbers ``a`` (eq. 18)::

    b_k = (a_1 + ... + a_k) / (a_1 + ... + a_{K-1}),   k = 1 .. K-2.

With the full knot vector ``B = (0, b_1, ..., b_{K-2}, 1)`` (``B_0 = 0``, ``B_{K-1} = 1``) the
memberships are quadratic splines built from the Zadeh z-function (eqs. 14-16, repaired in the
project note, section 3)::

    z(x; l, h) = 1 - 2 u^2        for u = (x - l) / (h - l) in [0, 1/2]
                 2 (1 - u)^2      for u in (1/2, 1]          (1 left of l, 0 right of h)
    s(x; l, h) = 1 - z(x; l, h)

``mu_1 = z(x; B_0, B_1)``, ``mu_k = s(x; B_{k-2}, B_{k-1})`` left of ``B_{k-1}`` and
``z(x; B_{k-1}, B_k)`` right of it, ``mu_K = s(x; B_{K-2}, B_{K-1})``. On every knot interval
``[B_j, B_{j+1}]`` exactly two memberships are non-zero, ``mu_j = z`` and ``mu_{j+1} = 1 - z``
(0-based indices), so the partition sums to one and is C1 in ``x`` wherever the knots are
distinct. Coincident knots (a zero ``a_k``) give a jump; the convention is right-continuity:
``x`` belongs to the last interval ``j`` with ``B_j <= x`` (the last one for ``x >= 1``), and a
zero-width interval contributes ``u = 0``. Inputs outside [0, 1] are clamped, so the memberships
are constant there and their x-derivatives are zero.

A first-order TSK system with a complete rule base over ``d`` such partitions is (eq. 11, no
normalising division since the rule weights already sum to one)::

    f(x) = sum_l w_l(x) (c_l0 + c_l1 x_1 + ... + c_ld x_d),   w_l = prod_m mu^(m)_{l_m}(x_m),

linear in the consequents ``c``; :func:`tsk_regressors` returns the regressors of ``f`` and of
its input derivatives (eq. 21), :func:`tsk_breakpoint_derivatives` their derivatives with
respect to the breakpoints (needed by the variable-projection Jacobian); an identified system
is evaluated by :class:`~problems.quadrotor.fuzzy.tsk.TSKSystem`. Rules are ordered row-major over the inputs (the first input's
membership index varies slowest) and the consequent columns are rule-major:
column ``l * (d + 1) + j`` holds ``w_l`` times ``(1, x_1, ..., x_d)[j]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from evo.messages import shown

__all__ = [
    "breakpoints",
    "breakpoints_jacobian",
    "knots",
    "memberships_at",
    "partition",
    "partition_derivatives",
    "uniform_breakpoints",
    "tsk_regressors",
    "tsk_breakpoint_derivatives",
    "tsk_rule_derivatives",
    "rule_product",
    "replace_factor",
    "check_memberships",
    "tsk_inputs",
]


# --------------------------------------------------------------------------------------------
# eq. 18: unconstrained a -> ordered breakpoints b
# --------------------------------------------------------------------------------------------


def _check_a(a: np.ndarray) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim < 1 or arr.shape[-1] < 1:
        raise ValueError(
            f"a must have shape (..., K-1) with K-1 >= 1 non-negative numbers; got shape {arr.shape}"
        )
    # the common case in three reductions: non-negative (NaN fails the comparison), finite
    # (a sum of non-negative numbers is finite only if every one is) and not all zero
    sums = arr.sum(axis=-1)
    if arr.size == 0 or (arr.min() >= 0 and np.isfinite(sums).all() and (sums > 0).all()):
        return arr
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"a must be finite; got {np.asarray(a).tolist()!r}")
    if np.any(arr < 0):
        raise ValueError(f"a must be non-negative; got {np.asarray(a).tolist()!r}")
    if np.any(np.all(arr == 0, axis=-1)):
        raise ValueError(
            "a must not be all zero (a zero sum defines no partition); "
            f"got {np.asarray(a).tolist()!r}"
        )
    raise ValueError(f"a must be finite (its sum overflows); got {np.asarray(a).tolist()!r}")


def breakpoints(a: np.ndarray) -> np.ndarray:
    """Interior breakpoints from non-negative numbers (eq. 18).

    Args:
        a: ``(..., K-1)`` non-negative finite numbers, not all zero (in the last axis).

    Returns:
        ``(..., K-2)`` non-decreasing breakpoints in [0, 1].

    Raises:
        ValueError: if ``a`` is non-finite, negative or all zero (the message says which).
    """
    arr = _check_a(a)
    s = np.cumsum(arr, axis=-1)
    return s[..., :-1] / s[..., -1:]


def breakpoints_jacobian(a: np.ndarray) -> np.ndarray:
    """d b_k / d a_m of eq. 18, shape ``(K-2, K-1)`` for ``a`` of shape ``(K-1,)``.

    ``d b_k / d a_m = ([m <= k] - b_k) / sum(a)``; ``a`` itself spans the null space (b depends
    only on the ratios of ``a``).
    """
    arr = _check_a(a)
    if arr.ndim != 1:
        raise ValueError(f"a must have shape (K-1,); got shape {arr.shape}")
    n = arr.shape[0]
    s = np.cumsum(arr)
    b = s[:-1] / s[-1:]  # breakpoints(arr), already checked
    lower = np.tri(n - 1, n, k=0)  # [m <= k] for k = 0..K-3, m = 0..K-2
    return (lower - b[:, None]) / arr.sum()


def uniform_breakpoints(memberships: int) -> np.ndarray:
    """The ``K - 2`` breakpoints of the uniform partition, ``k / (K - 1)``."""
    k = check_memberships(memberships)
    return np.arange(1, k - 1, dtype=np.float64) / (k - 1)


def check_memberships(memberships: int) -> int:
    """``memberships`` (K, memberships per partition) as an int; ValueError unless an integer >= 2."""
    if isinstance(memberships, bool) or not isinstance(memberships, int | np.integer):
        raise ValueError(f"memberships must be an integer >= 2; got {shown(memberships)}")
    if memberships < 2:
        raise ValueError(f"memberships must be an integer >= 2; got {shown(memberships)}")
    return int(memberships)


def knots(b: np.ndarray) -> np.ndarray:
    """The full knot vector ``(0, b_1, ..., b_{K-2}, 1)``, shape ``(K,)``.

    Raises:
        ValueError: if ``b`` is not 1-D, not finite, outside [0, 1] or decreasing.
    """
    arr = np.asarray(b, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"b must have shape (K-2,); got shape {arr.shape}")
    full = np.concatenate([[0.0], arr, [1.0]])
    if (np.diff(full) >= 0).all():  # in [0, 1], non-decreasing and finite (NaN compares False)
        return full
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"b must be finite; got {arr.tolist()!r}")
    if arr.size and (arr.min() < 0 or arr.max() > 1):
        raise ValueError(f"b must lie in [0, 1]; got {arr.tolist()!r}")
    raise ValueError(f"b must be non-decreasing; got {arr.tolist()!r}")


# --------------------------------------------------------------------------------------------
# eqs. 14-16: the memberships, their x-derivatives and their breakpoint derivatives
# --------------------------------------------------------------------------------------------


def _locate(x: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interval index j, local coordinate u, width w (0 where degenerate), inside mask."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"x must have shape (N,); got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x must be finite")
    n_int = B.shape[0] - 1
    xc = np.clip(x, 0.0, 1.0)
    j = np.clip(np.searchsorted(B, xc, side="right") - 1, 0, n_int - 1)
    lo = B[j]
    w = B[j + 1] - lo
    pos = w > 0
    safe_w = np.where(pos, w, 1.0)
    u = np.where(pos, (xc - lo) / safe_w, 0.0)
    u = np.clip(u, 0.0, 1.0)
    # derivatives wrt x vanish where the input was clamped or the interval is degenerate
    inside = pos & (x > 0.0) & (x < 1.0)
    return j, u, np.where(pos, w, 0.0), inside


def _zfun(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """z, dz/du and d2z/du2 of the normalised z-function on [0, 1]."""
    left = u <= 0.5
    z = np.where(left, 1.0 - 2.0 * u * u, 2.0 * (1.0 - u) ** 2)
    dz = np.where(left, -4.0 * u, -4.0 * (1.0 - u))
    d2z = np.where(left, -4.0, 4.0)
    return z, dz, d2z


def _memberships(x: np.ndarray, B: np.ndarray):
    """``(mu, dmu)`` of :func:`partition` at knots ``B``, and the interval data
    ``(j, u, w, inside, dz, d2z)`` that :func:`partition_derivatives` builds on."""
    K = B.shape[0]
    j, u, w, inside = _locate(x, B)
    z, dz, d2z = _zfun(u)
    n = np.arange(j.shape[0])
    mu = np.zeros((j.shape[0], K))
    dmu = np.zeros((j.shape[0], K))
    mu[n, j] = z
    mu[n, j + 1] = 1.0 - z
    g = np.where(inside, dz / np.where(w > 0, w, 1.0), 0.0)
    dmu[n, j] = g
    dmu[n, j + 1] = -g
    return mu, dmu, (j, u, w, inside, dz, d2z)


def partition(x: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Memberships of a Zadeh-type fuzzy partition and their x-derivatives (eqs. 14-16).

    Args:
        x: ``(N,)`` inputs, normalised to [0, 1] (values outside are clamped).
        b: ``(K-2,)`` non-decreasing interior breakpoints in [0, 1].

    Returns:
        ``(mu, dmu)``, each ``(N, K)``: ``mu[n, k]`` is membership ``k`` at ``x[n]``, ``dmu`` its
        derivative d mu / dx. Rows of ``mu`` sum to one.
    """
    mu, dmu, _ = memberships_at(x, b)
    return mu, dmu


def memberships_at(x: np.ndarray, b: np.ndarray) -> tuple:
    """What :func:`partition` computes at breakpoints ``b``, in the form that
    :func:`partition_derivatives` can start from (its ``at``): for callers that need both at
    the same breakpoints and compute the memberships once."""
    return _memberships(x, knots(b))


def partition_derivatives(
    x: np.ndarray, b: np.ndarray, at: tuple | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Memberships, x-derivatives and their derivatives with respect to the breakpoints.

    Args:
        x: ``(N,)`` normalised inputs.
        b: ``(K-2,)`` interior breakpoints.
        at: :func:`memberships_at` of the same ``x`` and ``b``, if already computed (the
            result is then the same, bit for bit, without computing them again).

    Returns:
        ``(mu, dmu, mu_b, dmu_b)``: ``mu`` and ``dmu`` as in :func:`partition`, ``(N, K)``;
        ``mu_b[n, k, i] = d mu_k / d b_i`` and ``dmu_b[n, k, i] = d (d mu_k / dx) / d b_i``,
        each ``(N, K, K-2)``. Zero on degenerate (zero-width) intervals.
    """
    B = knots(b)
    K = B.shape[0]
    mu, dmu, (j, u, w, inside, dz, d2z) = _memberships(x, B) if at is None else at
    N = j.shape[0]
    pos = w > 0
    sw = np.where(pos, w, 1.0)
    # u = (x - B_j) / w, w = B_{j+1} - B_j: du/dB_j = (u - 1)/w, du/dB_{j+1} = -u/w
    # (for clamped inputs the clamped value enters, which is constant: same formulas hold)
    du_lo = np.where(pos, (u - 1.0) / sw, 0.0)
    du_hi = np.where(pos, -u / sw, 0.0)
    # d/dB of dz/dx = z'(u)/w:  z'' du/dB / w - z' (dw/dB) / w^2 with dw/dB_j = -1, dw/dB_{j+1} = 1
    dg_lo = np.where(inside, d2z * du_lo / sw + dz / sw**2, 0.0)
    dg_hi = np.where(inside, d2z * du_hi / sw - dz / sw**2, 0.0)
    n = np.arange(N)
    full_mu = np.zeros((N, K, K))  # derivative wrt every knot B_0..B_{K-1}
    full_dmu = np.zeros((N, K, K))
    full_mu[n, j, j] = dz * du_lo
    full_mu[n, j, j + 1] = dz * du_hi
    full_mu[n, j + 1, j] = -dz * du_lo
    full_mu[n, j + 1, j + 1] = -dz * du_hi
    full_dmu[n, j, j] = dg_lo
    full_dmu[n, j, j + 1] = dg_hi
    full_dmu[n, j + 1, j] = -dg_lo
    full_dmu[n, j + 1, j + 1] = -dg_hi
    return mu, dmu, full_mu[:, :, 1:-1], full_dmu[:, :, 1:-1]


# --------------------------------------------------------------------------------------------
# eq. 11 and 21: first-order TSK systems over d partitions
# --------------------------------------------------------------------------------------------


def rule_product(factors: Sequence[np.ndarray], axis: int = 1) -> np.ndarray:
    """Row-major outer product over inputs along the membership axis: the rule weights (eq. 11).

    Args:
        factors: ``d`` arrays with the memberships of input ``m`` (or their derivatives) on
            axis ``axis``, ``K_m`` long, and the same leading axes (samples); trailing axes
            broadcast. For example ``(N, K_m)`` (``axis=1``), ``(K_m, N)`` (``axis=0``) or
            ``(N, K_m, k)`` with some factors ``(N, K_m, 1)``.
        axis: the membership axis (non-negative).

    Returns:
        The product with the ``d`` membership axes merged into one of length ``K_1 ... K_d`` at
        ``axis``, the first input's index varying slowest: e.g. ``(N, K_1 ... K_d)``.
    """
    out = factors[0]
    for f in factors[1:]:
        prod = np.expand_dims(out, axis + 1) * np.expand_dims(f, axis)
        shape = prod.shape
        out = prod.reshape(shape[:axis] + (shape[axis] * shape[axis + 1],) + shape[axis + 2 :])
    return out


def replace_factor(factors: Sequence[np.ndarray], m: int, factor: np.ndarray) -> list:
    """``factors`` with entry ``m`` replaced by ``factor`` (e.g. a membership by its derivative)."""
    out = list(factors)
    out[m] = factor
    return out


def tsk_inputs(x: np.ndarray) -> np.ndarray:
    """``x`` as ``(N, d)`` float inputs (``(N,)`` is one input)."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(f"x must have shape (N, d) with d >= 1; got shape {np.shape(x)}")
    return arr


def tsk_regressors(
    x: np.ndarray,
    memberships: Sequence[tuple[np.ndarray, np.ndarray]],
    consequent_order: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Regressors of a first-order TSK system and of its input derivatives (eqs. 11, 21).

    Args:
        x: ``(N, d)`` normalised inputs (``(N,)`` for d = 1).
        memberships: ``d`` pairs ``(mu, dmu)`` from :func:`partition` (or another membership
            family), each ``(N, K_m)``.
        consequent_order: 1 (local linear consequents) or 0 (a constant per rule).

    Returns:
        ``(F, G)``: ``F`` ``(N, P)`` with ``f(x) = F @ c`` and ``G`` ``(N, P, d)`` with
        ``df/dx_m = G[:, :, m] @ c``, where ``P = K_1 ... K_d (d + 1)`` (``K_1 ... K_d`` for
        order 0).
    """
    x = tsk_inputs(x)
    N, d = x.shape
    if len(memberships) != d:
        raise ValueError(
            f"memberships must hold one (mu, dmu) pair per input ({d}); got {len(memberships)}"
        )
    mus = [m[0] for m in memberships]
    dmus = [m[1] for m in memberships]
    X = np.concatenate([np.ones((N, 1)), x], axis=1)  # (N, d+1)
    if not consequent_order:
        X = X[:, :1]
    n_x = X.shape[1]
    w = rule_product(mus)
    R = w.shape[1]
    F = (w[:, :, None] * X[:, None, :]).reshape(N, R * n_x)
    G = np.empty((N, R, n_x, d))
    for m in range(d):
        dw = rule_product(replace_factor(mus, m, dmus[m]))
        G[:, :, :, m] = dw[:, :, None] * X[:, None, :]
        if n_x > 1:
            G[:, :, m + 1, m] += w
    return F, G.reshape(N, R * n_x, d)


def tsk_breakpoint_derivatives(
    x: np.ndarray,
    derivatives: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives of the TSK regressors with respect to every input's breakpoints.

    Args:
        x: ``(N, d)`` normalised inputs.
        derivatives: ``d`` tuples ``(mu, dmu, mu_b, dmu_b)`` from :func:`partition_derivatives`.

    Returns:
        ``(F_b, G_b)`` of shapes ``(N, P, nb)`` and ``(N, P, d, nb)``: the derivatives of ``F``
        and ``G`` of :func:`tsk_regressors` with respect to the breakpoints, ``nb = sum_m (K_m -
        2)``, ordered input by input.
    """
    x = tsk_inputs(x)
    N, d = x.shape
    if len(derivatives) != d:
        raise ValueError(f"derivatives must hold one tuple per input ({d}); got {len(derivatives)}")
    mus = [t[0] for t in derivatives]
    dmus = [t[1] for t in derivatives]
    X = np.concatenate([np.ones((N, 1)), x], axis=1)
    R = int(np.prod([m.shape[1] for m in mus]))
    nb = sum(t[2].shape[2] for t in derivatives)
    Fb = np.zeros((N, R, d + 1, nb))
    Gb = np.zeros((N, R, d + 1, d, nb))
    col = 0
    for m in range(d):
        mu_b, dmu_b = derivatives[m][2], derivatives[m][3]
        for k in range(mu_b.shape[2]):
            wb = rule_product(replace_factor(mus, m, mu_b[:, :, k]))
            Fb[:, :, :, col] = wb[:, :, None] * X[:, None, :]
            for mp in range(d):
                if mp == m:
                    factors = replace_factor(mus, m, dmu_b[:, :, k])
                else:
                    factors = replace_factor(replace_factor(mus, mp, dmus[mp]), m, mu_b[:, :, k])
                dwb = rule_product(factors)
                Gb[:, :, :, mp, col] = dwb[:, :, None] * X[:, None, :]
                Gb[:, :, mp + 1, mp, col] += wb
            col += 1
    return Fb.reshape(N, R * (d + 1), nb), Gb.reshape(N, R * (d + 1), d, nb)


def tsk_rule_derivatives(
    derivatives: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rule weights and their input and breakpoint derivatives (no consequent factor).

    The factored form of :func:`tsk_breakpoint_derivatives`, which the variable-projection
    Jacobian contracts with the consequents without materialising the regressor derivatives.

    Args:
        derivatives: ``d`` tuples ``(mu, dmu, mu_b, dmu_b)`` from :func:`partition_derivatives`.

    Returns:
        ``(w, w_x, w_b, w_xb)`` with ``w`` ``(N, R)`` the rule weights, ``w_x[n, l, m] = d w_l /
        d x_m`` ``(N, R, d)``, ``w_b[n, l, k] = d w_l / d b_k`` ``(N, R, nb)`` and
        ``w_xb[n, l, m, k] = d^2 w_l / d x_m d b_k`` ``(N, R, d, nb)``.
    """
    d = len(derivatives)
    mus = [t[0] for t in derivatives]
    dmus = [t[1] for t in derivatives]
    N = mus[0].shape[0]
    w = rule_product(mus)
    R = w.shape[1]
    nb = sum(t[2].shape[2] for t in derivatives)
    w_x = np.empty((N, R, d))
    for m in range(d):
        w_x[:, :, m] = rule_product(replace_factor(mus, m, dmus[m]))
    w_b = np.empty((N, R, nb))
    w_xb = np.empty((N, R, d, nb))
    # factors (N, K_m, 1) broadcast against the breakpoint axis of mu_b, dmu_b (N, K_m, k)
    mus3 = [mu[:, :, None] for mu in mus]
    dmus3 = [dmu[:, :, None] for dmu in dmus]
    col = 0
    for m in range(d):
        mu_b, dmu_b = derivatives[m][2], derivatives[m][3]
        n_b = mu_b.shape[2]
        w_b[:, :, col : col + n_b] = rule_product(replace_factor(mus3, m, mu_b))
        for mp in range(d):
            if mp == m:
                factors = replace_factor(mus3, m, dmu_b)
            else:
                factors = replace_factor(replace_factor(mus3, mp, dmus3[mp]), m, mu_b)
            w_xb[:, :, mp, col : col + n_b] = rule_product(factors)
        col += n_b
    return w, w_x, w_b, w_xb
