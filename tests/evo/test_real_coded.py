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


def _line_pairs(parents: np.ndarray, kids: np.ndarray):
    """Per pair: the children's offsets from the parents' mean over the parents' half-difference.

    On the parents' line every variable gives the same ratio (+-beta_q), so the spread of the
    ratios within a pair is ~0; per-variable SBX gives each variable its own.
    """
    a, b = parents[0::2].astype(float), parents[1::2].astype(float)
    c1 = kids[0::2].astype(float)
    mean, half = (a + b) / 2, (a - b) / 2
    ratio = (c1 - mean) / half  # first child relative to the first parent's side
    return ratio


def test_line_sbx_keeps_children_on_the_parents_line_with_the_sbx_spread():
    # parents in the middle of the range (the bounds do not truncate), differing in every gene
    eta, n_pairs, n_genes = 15.0, 3000, 5
    rng = np.random.default_rng(11)
    a = rng.integers(int(0.40 * TOP), int(0.45 * TOP), (n_pairs, n_genes))
    b = rng.integers(int(0.55 * TOP), int(0.60 * TOP), (n_pairs, n_genes))
    flip = rng.random((n_pairs, n_genes)) < 0.5  # the first parent is not always the lower one
    a, b = np.where(flip, b, a), np.where(flip, a, b)
    parents = np.empty((2 * n_pairs, n_genes), dtype=np.int64)
    parents[0::2], parents[1::2] = a, b
    kids = sbx_crossover(parents, 1.0, np.random.default_rng(3), TOP, eta=eta, line_rate=1.0)
    ratio = _line_pairs(parents, kids)
    # one ratio per pair: every variable moved by the same spread factor, in the same direction
    # (the children are m -+ beta (p1 - p2) / 2, so a linear constraint both parents meet holds)
    np.testing.assert_allclose(ratio, np.broadcast_to(ratio[:, :1], ratio.shape), atol=1e-6)
    # a linear constraint w . x = w . p1 that both parents meet (w orthogonal to p2 - p1)
    # holds for both children, up to the rounding to integer genes (<= 0.5 per gene)
    d = (parents[1::2] - parents[0::2]).astype(float)
    w = rng.normal(size=d.shape)
    w -= (np.sum(w * d, axis=1) / np.sum(d * d, axis=1))[:, None] * d
    for child in (kids[0::2], kids[1::2]):
        residual = np.sum(w * (child - parents[0::2]), axis=1)
        assert np.all(np.abs(residual) <= 0.5 * np.abs(w).sum(axis=1) + 1e-6)
    # the shared spread factor |ratio| follows SBX's analytic distribution; the side is a coin
    assert stats.kstest(np.abs(ratio[:, 0]), lambda x: sbx_spread_cdf(x, eta)).pvalue > 0.01
    assert stats.binomtest(int((ratio[:, 0] > 0).sum()), n_pairs).pvalue > 0.01
    # the two children are symmetric about the parents' mean, as in per-variable SBX
    np.testing.assert_allclose(kids[0::2] + kids[1::2], parents[0::2] + parents[1::2], atol=1.0)


def test_line_rate_one_over_n_recombines_that_share_of_pairs_along_the_line():
    n_pairs, n_genes = 4000, 4
    rng = np.random.default_rng(2)
    a = rng.integers(int(0.40 * TOP), int(0.45 * TOP), (n_pairs, n_genes))
    b = rng.integers(int(0.55 * TOP), int(0.60 * TOP), (n_pairs, n_genes))
    parents = np.empty((2 * n_pairs, n_genes), dtype=np.int64)
    parents[0::2], parents[1::2] = a, b
    kids = sbx_crossover(parents, 1.0, np.random.default_rng(4), TOP, eta=15.0, line_rate="1/n")
    ratio = _line_pairs(parents, kids)

    # a per-variable pair moves each gene with probability 1/2 and by its own factor: it is on
    # the line only if all four moved by equal factors, which has probability ~0
    def on_line(r):  # every gene moved (a copied gene has ratio 1), all by one factor
        return np.all(np.abs(r - r[:, :1]) < 1e-6, axis=1) & np.all(r != 1.0, axis=1)

    assert stats.binomtest(int(on_line(ratio).sum()), n_pairs, 1 / n_genes).pvalue > 0.01
    plain = sbx_crossover(parents, 1.0, np.random.default_rng(4), TOP, eta=15.0)
    assert not on_line(_line_pairs(parents, plain)).any()


def test_line_rate_zero_is_the_plain_sbx_and_bad_values_name_the_parameter():
    rng = np.random.default_rng(8)
    genes = rng.integers(0, 256, (50, 3))
    plain = sbx_crossover(genes, 0.9, np.random.default_rng(1), 255)
    np.testing.assert_array_equal(
        sbx_crossover(genes, 0.9, np.random.default_rng(1), 255, line_rate=0.0), plain
    )
    for bad in ("1/m", " 1/n", 1.5, -0.1, True):
        with pytest.raises(ValueError, match="line_rate must be a float in"):
            sbx_crossover(genes, 0.9, rng, 255, line_rate=bad)
