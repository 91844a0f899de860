"""Membership families: B-spline partitions against SciPy and finite differences, and the
regression matrix A(b) with every family and consequent order against independent torques."""

import numpy as np
import pytest
from jacobian_check import central_differences
from scipy.interpolate import BSpline
from test_regression import _smooth_states, finite_difference_torques

from problems.quadrotor.fuzzy import partitions as fuzzy
from problems.quadrotor.fuzzy.bspline import bspline_partition, full_knots
from problems.quadrotor.fuzzy.families import FAMILY_SPECS, ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.regression import Entry, TorqueRegression, unstack_torques
from problems.quadrotor.fuzzy.tsk import TSKSystem

#: every entry a function of (phi, theta): the structure of a full inertia tensor
FULL = tuple(Entry(f"D{r + 1}{s + 1}", (r, s), (0, 1)) for r in range(3) for s in range(r, 3))


def _inputs(rng, n=60):
    # inside, both ends, and clamped values outside [0, 1]
    return np.concatenate([rng.uniform(0, 1, n), [0.0, 1.0, -0.2, 1.3]])


@pytest.mark.parametrize("order", [2, 3, 4])
@pytest.mark.parametrize("n_interior", [0, 1, 3])
def test_bspline_memberships_match_scipy_and_sum_to_one(order, n_interior):
    rng = np.random.default_rng(10 * order + n_interior)
    b = np.sort(rng.uniform(0.05, 0.95, n_interior))
    x = _inputs(rng)
    mu, dmu = bspline_partition(x, b, order, knot_derivatives=False)
    t = full_knots(b, order)
    M = t.shape[0] - order
    assert mu.shape == (x.shape[0], n_interior + order)
    xc = np.clip(x, 0.0, 1.0 - 1e-14)  # SciPy's last interval is half-open
    inside = (x > 0) & (x < 1)
    for i in range(M):
        spline = BSpline(t, np.eye(M)[i], order - 1)
        np.testing.assert_allclose(mu[:, i], spline(xc), atol=1e-12)
        np.testing.assert_allclose(dmu[inside, i], spline.derivative()(x[inside]), atol=1e-10)
    assert np.all(dmu[~inside] == 0)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, atol=1e-14)
    assert mu.min() >= -1e-15


@pytest.mark.parametrize("order", [2, 3, 4])
def test_bspline_knot_derivatives_match_finite_differences(order):
    rng = np.random.default_rng(order)
    b = np.sort(rng.uniform(0.1, 0.9, 3))
    x = rng.uniform(0, 1, 80)
    # keep samples away from the knots, where order 2's x-derivative jumps
    x = x[np.min(np.abs(x[:, None] - np.concatenate([b, [0, 1]])[None]), axis=1) > 1e-3]
    mu, dmu, mu_b, dmu_b = bspline_partition(x, b, order)
    for which, got in ((0, mu_b), (1, dmu_b)):
        fd = central_differences(
            lambda bb, w=which: bspline_partition(x, bb, order, False)[w].ravel(), b, h=1e-7
        )
        np.testing.assert_allclose(got.reshape(-1, b.size), fd, atol=1e-6 * (np.abs(fd).max() + 1))


def test_family_names_and_errors():
    assert [parse_family(s).spec for s in FAMILY_SPECS] == list(FAMILY_SPECS)
    assert parse_family("zadeh") is ZADEH
    assert parse_family("bspline4").n_memberships(5) == 7
    assert ZADEH.n_memberships(5) == 5
    with pytest.raises(ValueError, match="family must be one of zadeh, bspline2"):
        parse_family("cubic")
    with pytest.raises(ValueError, match="order must be one of 2, 3, 4; got 5"):
        MembershipFamily("bspline", 5)


def test_zadeh_family_is_the_papers_partition():
    rng = np.random.default_rng(3)
    x, b = rng.uniform(0, 1, 40), np.sort(rng.uniform(0, 1, 3))
    pairs = zip(ZADEH.partition_derivatives(x, b), fuzzy.partition_derivatives(x, b), strict=True)
    for got, ref in pairs:
        assert np.array_equal(got, ref)


def _independent_torques(reg, bs, c, q, dq, ddq):
    """Euler-Lagrange torques of the fuzzy D (TSKSystem per entry, dD/dq by central
    differences in q, the Christoffel formula written out): no code shared with A(b)."""
    lo, hi = reg.ranges[:, 0], reg.ranges[:, 1]

    def D_of(qq):
        D = np.zeros((qq.shape[0], 3, 3))
        p = 0
        for i, e in enumerate(reg.entries):
            idx = list(e.inputs)
            sys = TSKSystem(
                bs[p : p + len(idx)], c[reg.columns[i]], reg.family, reg.consequent_order
            )
            p += len(idx)
            r, s = e.index
            D[:, r, s] = D[:, s, r] = sys((qq[:, idx] - lo[idx]) / (hi[idx] - lo[idx]))
        return D

    return finite_difference_torques(D_of, q, dq, ddq)


@pytest.mark.parametrize("family", ["bspline2", "bspline3", "bspline4", "zadeh"])
@pytest.mark.parametrize("order", [0, 1])
def test_A_c_equals_independent_torques_for_every_family(family, order):
    q, dq, ddq = _smooth_states(n=30, seed=11)
    lo, hi = q.min(axis=0), q.max(axis=0)
    pad = 0.01 * (hi - lo)  # the clamped range ends are not what is checked here
    reg = TorqueRegression(
        q, dq, ddq, memberships=4, entries=FULL, ranges=np.column_stack([lo - pad, hi + pad]),
        family=family, consequent_order=order,
    )  # fmt: skip
    lattice = parse_family(family).n_memberships(4)
    assert reg.n_linear == 6 * lattice**2 * (3 if order else 1)
    rng = np.random.default_rng(12)
    bs = [np.sort(rng.uniform(0.1, 0.9, 2)) for _ in range(12)]
    c = rng.normal(size=reg.n_linear)
    got = unstack_torques(reg.matrix(bs) @ c)
    ref = _independent_torques(reg, bs, c, q, dq, ddq)
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


@pytest.mark.parametrize("family", ["bspline2", "bspline4"])
@pytest.mark.parametrize("order", [0, 1])
def test_knot_derivative_products_match_finite_differences(family, order):
    q, dq, ddq = _smooth_states(n=40, seed=13)
    entries = (Entry("D11", (0, 0), ()), Entry("D13", (0, 2), (1,)), Entry("D23", (1, 2), (0, 1)))
    reg = TorqueRegression(q, dq, ddq, 5, entries, family=family, consequent_order=order)
    rng = np.random.default_rng(14)
    flat = np.sort(rng.uniform(0.1, 0.9, (3, 3)), axis=1).ravel()
    c = rng.normal(size=reg.n_linear)
    r = rng.normal(size=3 * q.shape[0])
    der = reg.derivatives(list(flat.reshape(3, 3)))
    fd_c = central_differences(lambda f: reg.matrix(list(f.reshape(3, 3))) @ c, flat, h=1e-7)
    fd_r = central_differences(lambda f: reg.matrix(list(f.reshape(3, 3))).T @ r, flat, h=1e-7)
    np.testing.assert_allclose(der.dA_c(c), fd_c, atol=1e-5 * (np.abs(fd_c).max() + 1))
    np.testing.assert_allclose(der.dAT_r(r), fd_r, atol=1e-5 * (np.abs(fd_r).max() + 1))


@pytest.mark.parametrize("b", [[0.6, 0.4], [0.2, np.nan], [-0.1, 0.5], [0.5, 1.2]])
def test_bspline_knots_must_be_ordered_in_the_unit_interval(b):
    with pytest.raises(ValueError, match="b must be non-decreasing, finite and in"):
        bspline_partition(np.zeros(3), np.array(b), 4)
