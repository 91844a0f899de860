"""SBX and polynomial mutation on decoded genes: distributions against their analytic CDFs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from evo.real_coded import polynomial_mutation, sbx_crossover

BITS = 30
TOP = (1 << BITS) - 1


def sbx_spread_cdf(beta: np.ndarray, eta: float) -> np.ndarray:
    """CDF of the unbounded SBX spread factor: density 0.5 (eta+1) b^eta, then 0.5 (eta+1) b^-(eta+2)."""
    beta = np.asarray(beta, dtype=float)
    return np.where(beta <= 1, 0.5 * beta ** (eta + 1), 1 - 0.5 * beta ** -(eta + 1))


@pytest.mark.parametrize("eta", [2.0, 15.0])
def test_sbx_spread_factor_follows_the_analytic_distribution(eta):
    n = 4000
    # parents symmetric about the middle of the range and close together: the bounds are far
    a, b = int(0.499 * TOP), TOP - int(0.499 * TOP)
    parents = np.tile(np.array([[a], [b]], dtype=np.int64), (n, 1))
    kids = sbx_crossover(parents, 1.0, np.random.default_rng(0), TOP, eta=eta, variable_rate=1.0)
    c1, c2 = kids[0::2, 0].astype(float), kids[1::2, 0].astype(float)
    spread = np.abs(c2 - c1) / (b - a)
    assert stats.kstest(spread, lambda x: sbx_spread_cdf(x, eta)).pvalue > 0.01
    # children symmetric about the parents' mean (up to the rounding to integers)
    np.testing.assert_allclose((c1 + c2) / 2, (a + b) / 2, atol=1.0)


@pytest.mark.parametrize("side", ["upper", "lower"])
def test_sbx_near_a_bound_follows_the_truncated_spread_and_never_piles_on_the_bound(side):
    # parents at 0.80 and 0.95 of the range (mirrored for the lower bound): the child towards
    # the bound has the spread factor of the unbounded SBX truncated at the bound factor
    # beta_max = 1 + 2 (distance to the bound) / (y2 - y1), CDF F(b) / F(beta_max), so no
    # child lands on the bound (a clipped one would, with probability about 10 % at eta = 2)
    eta, n = 2.0, 4000
    y1, y2 = 0.80, 0.95
    if side == "lower":
        y1, y2 = 1.0 - y2, 1.0 - y1
    a, b = round(y1 * TOP), round(y2 * TOP)
    parents = np.tile(np.array([[a], [b]], dtype=np.int64), (n, 1))
    kids = sbx_crossover(parents, 1.0, np.random.default_rng(5), TOP, eta=eta, variable_rate=1.0)
    pair = kids[:, 0].reshape(n, 2).astype(float)
    mean = (a + b) / 2
    if side == "upper":
        outer, bound, gap = pair.max(axis=1), TOP, TOP - b
    else:
        outer, bound, gap = pair.min(axis=1), 0, a
    beta_max = 1 + 2 * gap / (b - a)
    spread = np.abs(outer - mean) / ((b - a) / 2)
    assert np.mean(outer == bound) < 0.002  # analytically 0; up to rounding to integers
    assert spread.max() <= beta_max + 1e-6
    f_max = sbx_spread_cdf(beta_max, eta)
    assert (
        stats.kstest(spread, lambda x: np.minimum(sbx_spread_cdf(x, eta) / f_max, 1)).pvalue > 0.01
    )


def test_sbx_respects_bounds_rate_and_copies():
    rng = np.random.default_rng(1)
    top = 255
    genes = rng.integers(0, top + 1, (201, 7))
    kids = sbx_crossover(genes, 0.9, rng, top)
    assert kids.shape == genes.shape  # bounds: the truncated-spread test above
    np.testing.assert_array_equal(kids[-1], genes[-1])  # odd last row copied
    np.testing.assert_array_equal(sbx_crossover(genes, 0.0, rng, top), genes)
    same = np.repeat(genes[:1], 4, axis=0)
    np.testing.assert_array_equal(sbx_crossover(same, 1.0, rng, top), same)  # equal parents
    with pytest.raises(ValueError, match=r"eta \(the distribution index\) must be a float >= 0"):
        sbx_crossover(genes, 0.9, rng, top, eta=-1.0)
    with pytest.raises(ValueError, match=r"genes must lie in \[0, 255\]"):
        sbx_crossover(genes + 1, 0.9, rng, top)


def test_polynomial_mutation_of_a_central_value_is_the_truncated_polynomial_density():
    eta = 20.0
    n = 5000
    mid = TOP // 2
    genes = np.full((n, 1), mid, dtype=np.int64)
    out = polynomial_mutation(genes, np.random.default_rng(2), TOP, eta=eta, rate=1.0)
    delta = (out[:, 0] - mid) / TOP

    def cdf(d):
        # density proportional to (1 - |d|)^eta on [-1/2, 1/2] (the bounded operator at x = 1/2)
        d = np.clip(d, -0.5, 0.5)
        low = 2.0 ** -(eta + 1)
        half = (1 - low) / 2
        left = ((1 + np.minimum(d, 0)) ** (eta + 1) - low) / (2 * (1 - low))
        right = (1 - (1 - np.maximum(d, 0)) ** (eta + 1)) / (2 * (1 - low))
        return np.where(d <= 0, left, half / (1 - low) + right)

    assert stats.kstest(delta, cdf).pvalue > 0.01


def test_polynomial_mutation_bounds_and_rate():
    rng = np.random.default_rng(3)
    top = 15
    genes = np.concatenate([np.zeros((500, 4), np.int64), np.full((500, 4), top)])
    out = polynomial_mutation(genes, rng, top, eta=1.0, rate=1.0)
    assert (out[:500] > 0).any() and (out[500:] < top).any()  # moves away from the bounds
    # the bounded operator reaches a bound only at u = 0 or 1: from 0.1 and 0.9 of the range no
    # child lands on it, where a clipped unbounded step would put a share of them there
    near = np.repeat(np.array([[TOP // 10, TOP - TOP // 10]]), 4000, axis=0)
    moved = polynomial_mutation(near, np.random.default_rng(5), TOP, eta=1.0, rate=1.0)
    assert np.mean(moved[:, 0] == 0) < 0.002 and np.mean(moved[:, 1] == TOP) < 0.002
    assert (moved[:, 0] < TOP // 20).any() and (moved[:, 1] > TOP - TOP // 20).any()
    big = np.random.default_rng(4).integers(0, TOP, (2000, 10))
    changed = polynomial_mutation(big, rng, TOP) != big
    # default rate 1 / n_genes: about one gene in ten changes (binomial, 20000 draws)
    assert abs(changed.mean() - 0.1) < 0.01
    with pytest.raises(ValueError, match=r"rate must be a float in \[0, 1\]; got 1.5"):
        polynomial_mutation(big, rng, TOP, rate=1.5)


def test_boundary_mutation_sends_its_share_of_the_mutating_genes_to_each_bound():
    # central genes: the polynomial step (eta 20) reaches neither bound, so every gene on a
    # bound came from the boundary operator: expected share rate * b / 2 per bound
    genes = np.full((20000, 5), TOP // 2, dtype=np.int64)
    rate, b = 0.4, 0.25
    out = polynomial_mutation(
        genes, np.random.default_rng(7), TOP, eta=20.0, rate=rate, boundary_rate=b
    )
    n = genes.size
    for bound in (0, TOP):
        share = np.mean(out == bound)
        sd = np.sqrt(rate * b / 2 * (1 - rate * b / 2) / n)
        assert abs(share - rate * b / 2) < 4 * sd
    moved = (out != genes) & (out != 0) & (out != TOP)
    assert abs(moved.mean() - rate * (1 - b)) < 0.01  # the rest took the polynomial step
    # boundary_rate 1: every mutating gene lands on a bound
    all_bound = polynomial_mutation(
        genes, np.random.default_rng(8), TOP, rate=rate, boundary_rate=1.0
    )
    assert np.all((all_bound == genes) | (all_bound == 0) | (all_bound == TOP))
    assert abs(np.mean(all_bound != genes) - rate) < 0.01
    with pytest.raises(ValueError, match=r"boundary_rate must be a float in \[0, 1\]; got -0.1"):
        polynomial_mutation(genes, np.random.default_rng(9), TOP, boundary_rate=-0.1)
