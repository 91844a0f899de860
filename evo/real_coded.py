"""Real-coded variation on the decoded integer genes: SBX crossover and polynomial mutation.

The chromosome stays Gray-coded; these operators act on its decoded integer genes ``v`` in
``[0, max_value]`` (the engine decodes before and Gray-encodes after them), treating
``x = v / max_value`` as a real variable in ``[0, 1]`` and rounding the child back to the
nearest integer. They are the variation of NSGA-II (Deb et al. 2002), in the bounded forms of
Deb's reference implementation:

Simulated binary crossover, SBX (Deb and Agrawal 1995)
    Consecutive pairs recombine with probability ``rate``; within a pair each variable with
    probability ``variable_rate`` (default 1/2) and only where the parents differ. For parents
    ``y1 < y2`` and a uniform ``u``, the spread factor ``beta_q`` of each child is drawn from
    the density ``0.5 (eta + 1) beta^eta`` (``beta <= 1``), ``0.5 (eta + 1) / beta^(eta + 2)``
    (``beta > 1``), truncated so that the child stays within its bound: with
    ``beta = 1 + 2 (y1 - lower) / (y2 - y1)`` (``(upper - y2)`` for the second child) and
    ``alpha = 2 - beta^-(eta + 1)``, ``beta_q = (u alpha)^(1/(eta+1))`` if ``u <= 1/alpha``,
    else ``(1 / (2 - u alpha))^(1/(eta+1))``; the children are ``(y1 + y2)/2 -+ beta_q (y2 -
    y1)/2``, and they are swapped with probability 1/2. Far from the bounds ``alpha -> 2`` and
    the children are symmetric about the parents' mean with ``|c2 - c1| = beta_q |y2 - y1|``.
SBX along the parents' line (optional, ``line_rate`` r, default 0)
    A recombining pair is, with probability r, recombined along the line through the two
    parents instead: every variable in which they differ takes part, and all of them share one
    uniform ``u`` (so one spread factor ``beta_q``, up to the bound truncation) and one swap,
    so that the children are ``m -+ beta_q (p2 - p1) / 2`` about the parents' mean ``m``: the
    parents' difference vector scaled by one SBX step. Each variable's step keeps SBX's
    distribution, but the children stay on the parents' line, as with the arithmetic
    crossover of Michalewicz (1992, Genocop), which keeps a linear constraint that both
    parents meet with equality. Per-variable SBX moves along the axes; a front that lies on a
    constraint surface across them (TNK's, OSY's) is followed along that line.
    ``line_rate="1/n"`` means ``1 / n_genes``: half the pairs on two variables, one in six on
    six.
Polynomial mutation (Deb and Goyal 1996; the bounded form of Deb and Deb 2014)
    Each variable mutates with probability ``rate`` (default ``1 / n_genes``): with
    ``d1 = x - lower``, ``d2 = upper - x`` (range 1) and a uniform ``u``,
    ``delta = (2u + (1 - 2u)(1 - d1)^(eta+1))^(1/(eta+1)) - 1`` if ``u < 1/2``, else
    ``1 - (2(1 - u) + 2(u - 1/2)(1 - d2)^(eta+1))^(1/(eta+1))``, and ``x += delta``. For a
    variable in the middle of its range the perturbation has the density ``(1 - |delta|)^eta``
    truncated to ``[-1/2, 1/2]``; children never leave the bounds.
Boundary mutation (Michalewicz 1992, *Genetic Algorithms + Data Structures = Evolution
    Programs*, the boundary operator of Genocop)
    Optional (``boundary_rate`` b, default 0): a mutating variable is set to its lower or its
    upper bound (each with probability 1/2) with probability b, and takes the polynomial step
    otherwise. Constrained optima often lie on bounds (OSY's Pareto set has four of its six
    variables there), which the polynomial step, whose density vanishes at the bounds, reaches
    only by rounding.

Signatures (the engine passes ``max_value = 2**bits - 1``; both return a new int64 array):
``crossover(genes (n, n_genes), rate, rng, max_value, **params)`` and
``mutation(genes (n, n_genes), rng, max_value, **params)``. Every operator is marked with
``acts_on = "genes"`` (bit operators have no mark).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from evo.messages import shown

__all__ = ["acts_on_genes", "sbx_crossover", "polynomial_mutation"]


def acts_on_genes(operator: Callable) -> Callable:
    """Mark ``operator`` as working on decoded integer genes rather than on chromosome bits."""
    operator.acts_on = "genes"
    return operator


def _check_genes(genes: np.ndarray, max_value: int) -> np.ndarray:
    g = np.asarray(genes)
    if g.ndim != 2 or g.dtype == bool or not np.issubdtype(g.dtype, np.integer):
        raise ValueError(
            f"genes must be an integer array of shape (n_individuals, n_genes); got "
            f"{g.dtype} of shape {g.shape}"
        )
    if isinstance(max_value, bool) or not isinstance(max_value, int | np.integer) or max_value < 1:
        raise ValueError(f"max_value must be an integer >= 1; got {shown(max_value)}")
    if g.size and (g.min() < 0 or g.max() > max_value):
        raise ValueError(
            f"genes must lie in [0, {max_value}]; got values in [{g.min()}, {g.max()}]"
        )
    return g.astype(np.int64, copy=False)


def _check_probability(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name} must be a float in [0, 1]; got {shown(value)}")
    if not 0.0 <= float(value) <= 1.0:
        raise ValueError(f"{name} must be a float in [0, 1]; got {shown(value)}")
    return float(value)


def _check_eta(eta: float) -> float:
    if isinstance(eta, bool) or not isinstance(eta, int | float | np.floating) or not eta >= 0:
        raise ValueError(f"eta (the distribution index) must be a float >= 0; got {shown(eta)}")
    return float(eta)


def _to_genes(x: np.ndarray, max_value: int) -> np.ndarray:
    return np.clip(np.rint(x * max_value), 0, max_value).astype(np.int64)


def _line_rate(value: float | str, n_genes: int) -> float:
    """``line_rate`` as a probability: a float in [0, 1], or ``"1/n"`` for ``1 / n_genes``."""
    if isinstance(value, str):
        if value != "1/n":
            raise ValueError(f'line_rate must be a float in [0, 1] or "1/n"; got {shown(value)}')
        return 1.0 / max(n_genes, 1)
    return _check_probability("line_rate", value)


def _sbx_spread(u: np.ndarray, beta: np.ndarray, eta: float) -> np.ndarray:
    """The bounded SBX spread factor ``beta_q`` for uniforms ``u`` and bound factors ``beta``."""
    alpha = 2.0 - np.power(beta, -(eta + 1.0))
    ua = u * alpha
    with np.errstate(divide="ignore"):
        low = np.power(ua, 1.0 / (eta + 1.0))
        high = np.power(1.0 / np.maximum(2.0 - ua, 1e-300), 1.0 / (eta + 1.0))
    return np.where(u <= 1.0 / alpha, low, high)


@acts_on_genes
def sbx_crossover(
    genes: np.ndarray,
    rate: float,
    rng: np.random.Generator,
    max_value: int,
    eta: float = 15.0,
    variable_rate: float = 0.5,
    line_rate: float | str = 0.0,
) -> np.ndarray:
    """Simulated binary crossover of consecutive pairs on decoded genes (module docstring).

    Args:
        genes: ``(n, n_genes)`` integer genes in ``[0, max_value]``; rows (0, 1), (2, 3), ...
            are pairs, an odd last row is copied.
        rate: probability in [0, 1] that a pair recombines.
        rng: the generator (per pair one uniform; per pair and gene three uniforms; with
            ``line_rate > 0`` one more per pair).
        max_value: the largest gene value (``2**bits - 1``).
        eta: distribution index (>= 0; larger keeps children closer to their parents).
        variable_rate: probability that a gene of a recombining pair takes part.
        line_rate: probability in [0, 1] that a recombining pair is recombined along the line
            through the parents (module docstring), or ``"1/n"`` for ``1 / n_genes``. 0 draws
            no extra random numbers, so the result is the plain SBX's.

    Returns:
        int64 ``(n, n_genes)`` children.
    """
    g = _check_genes(genes, max_value)
    rate = _check_probability("rate", rate)
    variable_rate = _check_probability("variable_rate", variable_rate)
    eta = _check_eta(eta)
    line_rate = _line_rate(line_rate, g.shape[1])
    n_pairs = g.shape[0] // 2
    out = g.copy()
    if n_pairs == 0 or g.shape[1] == 0:
        return out
    x = g[: 2 * n_pairs] / float(max_value)
    a, b = x[0::2], x[1::2]
    do_pair = rng.random(n_pairs) < rate
    draws = rng.random((3, n_pairs, g.shape[1]))
    differ = np.abs(a - b) > 1e-14
    active = do_pair[:, None] & (draws[0] < variable_rate) & differ
    u, swap = draws[1], draws[2] < 0.5
    if line_rate > 0.0:  # drawn only when asked for: rate 0 is bit-identical to before
        line = (rng.random(n_pairs) < line_rate)[:, None]
        active = np.where(line, do_pair[:, None] & differ, active)
        u = np.where(line, u[:, :1], u)
        # one swap for the pair: the first child is the one on the first parent's side in
        # every variable (c1 is the lower child, so the orientation flips where a > b)
        swap = np.where(line, swap[:, :1] != (a > b), swap)
    y1, y2 = np.minimum(a, b), np.maximum(a, b)
    diff = np.where(active, y2 - y1, 1.0)
    beta_low = _sbx_spread(u, 1.0 + 2.0 * y1 / diff, eta)
    beta_high = _sbx_spread(u, 1.0 + 2.0 * (1.0 - y2) / diff, eta)
    mean = 0.5 * (y1 + y2)
    c1 = np.clip(mean - 0.5 * beta_low * (y2 - y1), 0.0, 1.0)
    c2 = np.clip(mean + 0.5 * beta_high * (y2 - y1), 0.0, 1.0)
    first = np.where(active, np.where(swap, c2, c1), a)
    second = np.where(active, np.where(swap, c1, c2), b)
    out[0 : 2 * n_pairs : 2] = np.where(active, _to_genes(first, max_value), g[0 : 2 * n_pairs : 2])
    out[1 : 2 * n_pairs : 2] = np.where(
        active, _to_genes(second, max_value), g[1 : 2 * n_pairs : 2]
    )
    return out


@acts_on_genes
def polynomial_mutation(
    genes: np.ndarray,
    rng: np.random.Generator,
    max_value: int,
    eta: float = 20.0,
    rate: float | None = None,
    boundary_rate: float = 0.0,
) -> np.ndarray:
    """Bounded polynomial mutation on decoded genes, optionally with boundary mutation.

    Args:
        genes: ``(n, n_genes)`` integer genes in ``[0, max_value]``.
        rng: the generator (two uniforms per gene).
        max_value: the largest gene value (``2**bits - 1``).
        eta: distribution index (>= 0; larger means smaller steps).
        rate: per-gene mutation probability in [0, 1]; None means ``1 / n_genes``.
        boundary_rate: probability in [0, 1] that a mutating gene is set to one of its two
            bounds (0 or ``max_value``, each with probability 1/2) instead of taking the
            polynomial step (module docstring). 0 draws no extra random numbers, so the
            result is the plain polynomial mutation's.

    Returns:
        int64 ``(n, n_genes)`` mutated genes, always within ``[0, max_value]``.
    """
    g = _check_genes(genes, max_value)
    eta = _check_eta(eta)
    n, n_genes = g.shape
    if g.size == 0:
        return g.copy()
    rate = 1.0 / n_genes if rate is None else _check_probability("rate", rate)
    boundary_rate = _check_probability("boundary_rate", boundary_rate)
    x = g / float(max_value)
    draws = rng.random((2, n, n_genes))
    mutate = draws[0] < rate
    u = draws[1]
    power = eta + 1.0
    # d1 = x, d2 = 1 - x: (1 - d1) = 1 - x on the low side, (1 - d2) = x on the high side
    low_side = np.power(2.0 * u + (1.0 - 2.0 * u) * np.power(1.0 - x, power), 1.0 / power) - 1.0
    high_side = 1.0 - np.power(2.0 * (1.0 - u) + 2.0 * (u - 0.5) * np.power(x, power), 1.0 / power)
    delta = np.where(u < 0.5, low_side, high_side)
    child = _to_genes(np.clip(x + delta, 0.0, 1.0), max_value)
    if boundary_rate > 0.0:  # drawn only when asked for: rate 0 is bit-identical to before
        bound = rng.random((2, n, n_genes))
        child = np.where(bound[0] < boundary_rate, np.where(bound[1] < 0.5, 0, max_value), child)
    return np.where(mutate, child, g)
