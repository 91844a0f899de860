"""Zadeh partitions and TSK systems against analytic values and finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from problems.quadrotor.fuzzy.partitions import (
    breakpoints,
    breakpoints_jacobian,
    knots,
    partition,
    partition_derivatives,
    replace_factor,
    rule_product,
    tsk_breakpoint_derivatives,
    tsk_regressors,
    tsk_rule_derivatives,
    uniform_breakpoints,
)
from problems.quadrotor.fuzzy.tsk import TSKSystem


def _zadeh_z(x, lo, hi):
    """The z-function written out directly from the note (independent of the module)."""
    out = np.empty_like(x)
    for n, v in enumerate(x):
        if v <= lo:
            out[n] = 1.0
        elif v <= (lo + hi) / 2:
            out[n] = 1 - 2 * ((v - lo) / (hi - lo)) ** 2
        elif v <= hi:
            out[n] = 2 * ((v - hi) / (hi - lo)) ** 2
        else:
            out[n] = 0.0
    return out


def _reference_partition(x, b):
    B = np.concatenate([[0.0], b, [1.0]])
    K = len(B)
    mu = np.zeros((len(x), K))
    mu[:, 0] = _zadeh_z(x, B[0], B[1])
    for k in range(1, K - 1):
        s = 1 - _zadeh_z(x, B[k - 1], B[k])
        z = _zadeh_z(x, B[k], B[k + 1])
        mu[:, k] = np.where(x <= B[k], s, z)
    mu[:, K - 1] = 1 - _zadeh_z(x, B[K - 2], B[K - 1])
    return mu


def test_paper_chromosome_gives_paper_breakpoints(paper_chromosome):
    genes, paper_b = paper_chromosome
    a = genes.astype(float).reshape(6, 4)
    np.testing.assert_allclose(breakpoints(a), paper_b, atol=5e-5)
    for group, expected in zip(a, paper_b, strict=True):
        np.testing.assert_allclose(breakpoints(group), expected, atol=5e-5)


@pytest.mark.parametrize(
    ("a", "word"),
    [([0, 0, 0, 0], "all zero"), ([1, -1, 2, 3], "non-negative"), ([1, np.nan, 2, 3], "finite")],
)
def test_breakpoints_rejects_bad_a(a, word):
    with pytest.raises(ValueError, match=word):
        breakpoints(a)


def test_breakpoints_jacobian_matches_finite_differences():
    a = np.array([0.3, 1.2, 0.7, 2.0])
    J = breakpoints_jacobian(a)
    h = 1e-7
    fd = np.column_stack(
        [(breakpoints(a + h * e) - breakpoints(a - h * e)) / (2 * h) for e in np.eye(4)]
    )
    np.testing.assert_allclose(J, fd, atol=1e-8)
    np.testing.assert_allclose(J @ a, 0.0, atol=1e-12)  # scale invariance


def test_uniform_breakpoints_and_knots_validation():
    np.testing.assert_allclose(uniform_breakpoints(5), [0.25, 0.5, 0.75])
    with pytest.raises(ValueError, match="non-decreasing"):
        knots([0.5, 0.2, 0.7])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        knots([0.5, 1.2, 1.3])


def test_partition_matches_written_out_definition():
    rng = np.random.default_rng(0)
    b = np.array([0.15, 0.4, 0.8])
    x = np.concatenate([rng.uniform(0, 1, 200), [0.0, 1.0, 0.15, 0.4, 0.8, 0.275]])
    mu, _ = partition(x, b)
    np.testing.assert_allclose(mu, _reference_partition(x, b), atol=1e-14)
    # the midpoint of an interval is where the two neighbours are both 1/2
    mid, _ = partition(np.array([0.275]), b)
    np.testing.assert_allclose(mid[0], [0, 0.5, 0.5, 0, 0], atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.01, 10.0), min_size=2, max_size=6),
    st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30),
)
def test_partition_sums_to_one(a, xs):
    b = breakpoints(np.array(a))
    mu, dmu = partition(np.array(xs), b)
    assert mu.shape == (len(xs), len(a) + 1)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(dmu.sum(axis=1), 0.0, atol=1e-9)
    assert np.all(mu >= -1e-15) and np.all(mu <= 1 + 1e-15)


def test_partition_is_c1_at_knots_and_midpoints():
    b = np.array([0.2, 0.35, 0.7])
    eps = 1e-9
    for p in [0.2, 0.35, 0.7, 0.1, 0.275, 0.525, 0.85]:
        lo_mu, lo_d = partition(np.array([p - eps]), b)
        hi_mu, hi_d = partition(np.array([p + eps]), b)
        np.testing.assert_allclose(lo_mu, hi_mu, atol=1e-7)
        np.testing.assert_allclose(lo_d, hi_d, atol=1e-6)


def _random_points(rng, b, n):
    """Random points away from knots and interval midpoints (where second derivatives jump)."""
    B = np.concatenate([[0.0], b, [1.0]])
    special = np.concatenate([B, (B[1:] + B[:-1]) / 2])
    x = rng.uniform(0.001, 0.999, 4 * n)
    keep = np.min(np.abs(x[:, None] - special[None, :]), axis=1) > 1e-4
    return x[keep][:n]


def test_dmu_and_breakpoint_derivatives_match_finite_differences():
    rng = np.random.default_rng(1)
    b = np.array([0.12, 0.5, 0.63])
    x = _random_points(rng, b, 100)
    mu, dmu, mu_b, dmu_b = partition_derivatives(x, b)
    m0, d0 = partition(x, b)
    np.testing.assert_array_equal(mu, m0)
    np.testing.assert_array_equal(dmu, d0)
    h = 1e-7
    fd = (partition(x + h, b)[0] - partition(x - h, b)[0]) / (2 * h)
    np.testing.assert_allclose(dmu, fd, atol=1e-5)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        mp, dp = partition(x, b + e)
        mm, dm = partition(x, b - e)
        np.testing.assert_allclose(mu_b[:, :, k], (mp - mm) / (2 * h), atol=1e-5)
        np.testing.assert_allclose(dmu_b[:, :, k], (dp - dm) / (2 * h), rtol=1e-6, atol=1e-4)


def test_coincident_breakpoints_are_handled():
    b = breakpoints(np.array([0.0, 3.0, 0.0, 1.0]))  # b = (0, 0.75, 0.75)
    x = np.linspace(0, 1, 41)
    mu, dmu = partition(x, b)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0)
    assert np.all(np.isfinite(dmu))
    *_, mu_b, dmu_b = partition_derivatives(x, b)
    assert np.all(np.isfinite(mu_b)) and np.all(np.isfinite(dmu_b))


def _reference_tsk(x, y, bx, by, c):
    """f(x, y) = sum_ij mu_i(x) nu_j(y) (c0 + c1 x + c2 y), rules row-major, written out."""
    mu = _reference_partition(x, bx)
    nu = _reference_partition(y, by)
    K1, K2 = mu.shape[1], nu.shape[1]
    C = c.reshape(K1, K2, 3)
    f = np.zeros_like(x)
    for i in range(K1):
        for j in range(K2):
            f += mu[:, i] * nu[:, j] * (C[i, j, 0] + C[i, j, 1] * x + C[i, j, 2] * y)
    return f


def test_tsk_two_inputs_matches_written_out_system_and_gradient():
    rng = np.random.default_rng(2)
    bx, by = np.array([0.3, 0.45, 0.9]), np.array([0.05, 0.5])  # K = 5 and 4
    x = np.column_stack([_random_points(rng, bx, 60), rng.uniform(0.01, 0.99, 60)])
    parts = [partition(x[:, 0], bx), partition(x[:, 1], by)]
    F, G = tsk_regressors(x, parts)
    assert F.shape == (60, 5 * 4 * 3) and G.shape == (60, 60, 2)
    c = rng.normal(size=F.shape[1])
    np.testing.assert_allclose(F @ c, _reference_tsk(x[:, 0], x[:, 1], bx, by, c), atol=1e-12)
    sys = TSKSystem([bx, by], c)
    np.testing.assert_allclose(sys(x), F @ c, atol=1e-12)
    h = 1e-6
    for m in range(2):
        e = np.zeros(2)
        e[m] = h
        fd = (sys(x + e) - sys(x - e)) / (2 * h)
        np.testing.assert_allclose(G[:, :, m] @ c, fd, atol=2e-5)
        np.testing.assert_allclose(sys.gradient(x)[:, m], fd, atol=2e-5)


def test_tsk_one_input_regressors():
    b = np.array([0.25, 0.5, 0.75])
    x = np.array([0.1, 0.6, 0.9])
    mu, dmu = partition(x, b)
    F, G = tsk_regressors(x, [(mu, dmu)])
    np.testing.assert_allclose(F[:, 0::2], mu)
    np.testing.assert_allclose(F[:, 1::2], mu * x[:, None])
    np.testing.assert_allclose(G[:, 1::2, 0], dmu * x[:, None] + mu)


def test_tsk_breakpoint_derivatives_match_finite_differences():
    rng = np.random.default_rng(3)
    bx, by = np.array([0.2, 0.55, 0.7]), np.array([0.33, 0.4, 0.8])
    x = np.column_stack([_random_points(rng, bx, 50), _random_points(rng, by, 50)])
    der = [partition_derivatives(x[:, 0], bx), partition_derivatives(x[:, 1], by)]
    Fb, Gb = tsk_breakpoint_derivatives(x, der)
    w, w_x, w_b, w_xb = tsk_rule_derivatives(der)
    np.testing.assert_allclose(Fb[:, 0::3, :], w_b)  # constant-term columns are the weights
    np.testing.assert_allclose(Gb[:, 0::3, :, :], w_xb)
    np.testing.assert_allclose(F_w := tsk_regressors(x, [d[:2] for d in der])[0][:, 0::3], w)
    assert F_w.shape == (50, 25)
    h = 1e-7

    def regs(bx_, by_):
        return tsk_regressors(x, [partition(x[:, 0], bx_), partition(x[:, 1], by_)])

    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        Fp, Gp = regs(bx + e[:3], by + e[3:])
        Fm, Gm = regs(bx - e[:3], by - e[3:])
        np.testing.assert_allclose(Fb[:, :, k], (Fp - Fm) / (2 * h), atol=1e-5)
        np.testing.assert_allclose(Gb[:, :, :, k], (Gp - Gm) / (2 * h), rtol=1e-5, atol=1e-4)


def test_tsk_system_validates_consequents():
    with pytest.raises(ValueError, match=r"shape \(10,\)"):
        TSKSystem([np.array([0.25, 0.5, 0.75])], np.zeros(7))


def test_rule_product_is_the_row_major_outer_product_on_any_axis():
    rng = np.random.default_rng(11)
    N, Ks = 4, (2, 3, 5)
    f = [rng.normal(size=(N, K)) for K in Ks]
    brute = np.empty((N, np.prod(Ks)))
    for n in range(N):
        brute[n] = [
            f[0][n, i] * f[1][n, j] * f[2][n, k]
            for i in range(2)
            for j in range(3)
            for k in range(5)
        ]
    np.testing.assert_array_equal(rule_product(f), brute)
    np.testing.assert_array_equal(rule_product([x.T for x in f], axis=0), brute.T)
    # a trailing axis broadcast against factors of length 1 there
    g = rng.normal(size=(N, 3, 7))
    mixed = rule_product(replace_factor([x[:, :, None] for x in f], 1, g))
    expected = np.stack([rule_product(replace_factor(f, 1, g[:, :, k])) for k in range(7)], axis=2)
    np.testing.assert_array_equal(mixed, expected)
    assert replace_factor(f, 0, g)[0] is g and replace_factor(f, 0, g)[1:] == f[1:]
    np.testing.assert_array_equal(rule_product(f[:1]), f[0])
