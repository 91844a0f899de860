"""The regression matrix A(b) against an independent inverse-dynamics computation."""

import numpy as np
import pytest

from problems.quadrotor.fuzzy.regression import (
    PAPER_ENTRIES,
    Entry,
    TorqueRegression,
    stack_torques,
    unstack_torques,
)
from problems.quadrotor.fuzzy.tsk import TSKSystem
from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics


def _smooth_states(n=80, seed=0):
    """A smooth attitude trajectory with analytic rates and accelerations (sums of sines)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2, n)
    amp = rng.uniform(0.2, 0.5, (3, 2))
    freq = rng.uniform(0.3, 1.5, (3, 2))
    ph = rng.uniform(0, 2 * np.pi, (3, 2))
    arg = 2 * np.pi * freq[None] * t[:, None, None] + ph[None]
    w = 2 * np.pi * freq[None]
    q = (amp * np.sin(arg)).sum(-1)
    dq = (amp * w * np.cos(arg)).sum(-1)
    ddq = (-amp * w**2 * np.sin(arg)).sum(-1)
    return q, dq, ddq


def _random_breakpoints(rng, n_parts, K=5):
    return [np.sort(rng.uniform(0.05, 0.95, K - 2)) for _ in range(n_parts)]


def _independent_torques(reg, bs, c, q, dq, ddq):
    """Torques with the fuzzy D plugged into the Euler-Lagrange equation, gradients by FD.

    Uses TSKSystem to evaluate each entry, central differences in q for dD/dq and the
    Christoffel formula written out per index: shares no code with the matrix assembly.
    """
    lo, hi = reg.ranges[:, 0], reg.ranges[:, 1]

    def D_of(qq):
        D = np.zeros((qq.shape[0], 3, 3))
        p = 0
        for i, e in enumerate(PAPER_ENTRIES):
            ce = c[reg.columns[i]]
            if not e.inputs:
                v = np.full(qq.shape[0], ce[0])
            else:
                idx = list(e.inputs)
                sys = TSKSystem(bs[p : p + len(idx)], ce)
                p += len(idx)
                v = sys((qq[:, idx] - lo[idx]) / (hi[idx] - lo[idx]))
            r, s = e.index
            D[:, r, s] = D[:, s, r] = v
        return D

    return finite_difference_torques(D_of, q, dq, ddq)


def finite_difference_torques(D_of, q, dq, ddq, h=1e-6):
    """Euler-Lagrange torques of the inertia matrix ``D_of(q)`` ``(N, 3, 3)``, with dD/dq by
    central differences and the Christoffel formula written out per index."""
    D = D_of(q)
    dD = np.zeros((q.shape[0], 3, 3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        dD[:, :, :, k] = (D_of(q + e) - D_of(q - e)) / (2 * h)
    tau = np.einsum("nij,nj->ni", D, ddq)
    for i in range(3):
        for j in range(3):
            for k in range(3):
                G = 0.5 * (dD[:, i, j, k] + dD[:, i, k, j] - dD[:, j, k, i])
                tau[:, i] += G * dq[:, j] * dq[:, k]
    return tau


def test_paper_structure_has_172_unknowns():
    q, dq, ddq = _smooth_states()
    reg = TorqueRegression(q, dq, ddq)
    assert reg.n_linear == 172
    assert reg.partition_names == (
        "D13(theta)", "D22(phi)", "D23(phi)", "D23(theta)", "D33(phi)", "D33(theta)",
    )  # fmt: skip
    A = reg.matrix(_random_breakpoints(np.random.default_rng(0), 6))
    assert A.shape == (3 * q.shape[0], 172)


def test_A_c_equals_independent_inverse_dynamics():
    q, dq, ddq = _smooth_states(seed=1)
    # ranges a little wider than the data: at the range ends the memberships are clamped and
    # their second derivative jumps, which the central differences of the reference resolve
    # only to O(h); the formula itself is what is checked here
    lo, hi = q.min(axis=0), q.max(axis=0)
    pad = 0.01 * (hi - lo)
    reg = TorqueRegression(q, dq, ddq, ranges=np.column_stack([lo - pad, hi + pad]))
    rng = np.random.default_rng(5)
    for _ in range(3):
        bs = _random_breakpoints(rng, 6)
        c = rng.normal(size=reg.n_linear)
        got = unstack_torques(reg.matrix(bs) @ c)
        ref = _independent_torques(reg, bs, c, q, dq, ddq)
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_constant_entries_reproduce_the_true_model_columns():
    # for Ix = Iy = Iz = 0.6 on theta = 0 the truth is D = 0.6 I with dD13/dtheta = -0.6:
    # D11 = 0.6, D22 = D33 = 0.6 (equal constant consequents) and D13 = -0.6 theta (equal
    # linear consequents) reproduce it exactly
    q, dq, ddq = _smooth_states(seed=2)
    q[:, 1] = 0.0
    dq[:, 1] = 0.0
    ddq[:, 1] = 0.0
    ranges = np.array([[-1.0, 1.0], [-1.0, 1.0], [-2.0, 2.0]])
    reg = TorqueRegression(q, dq, ddq, ranges=ranges)
    c = np.zeros(reg.n_linear)
    c[reg.columns[0]] = 0.6
    for name in ("D22", "D33"):
        i = [e.name for e in PAPER_ENTRIES].index(name)
        block = np.zeros(reg.columns[i].stop - reg.columns[i].start)
        d = len(PAPER_ENTRIES[i].inputs)
        block[0 :: d + 1] = 0.6  # c_l0 = 0.6 for every rule: f = 0.6 sum_l w_l = 0.6
        c[reg.columns[i]] = block
    # D13 = c_l0 + c_l1 x with x = (theta + 1) / 2: -0.6 theta = 0.6 - 1.2 x
    c[reg.columns[2].start + 0 : reg.columns[2].stop : 2] = 0.6
    c[reg.columns[2].start + 1 : reg.columns[2].stop : 2] = -1.2
    bs = _random_breakpoints(np.random.default_rng(3), 6)
    tau = unstack_torques(reg.matrix(bs) @ c)
    np.testing.assert_allclose(tau, inverse_dynamics(q, dq, ddq, QuadrotorParams()), atol=1e-12)


def test_fit_is_exact_when_truth_is_in_the_model_class():
    q, dq, ddq = _smooth_states(n=120, seed=4)
    reg = TorqueRegression(q, dq, ddq)
    rng = np.random.default_rng(6)
    bs = _random_breakpoints(rng, 6)
    A = reg.matrix(bs)
    y = A @ rng.normal(size=reg.n_linear)
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    assert np.linalg.norm(A @ c - y) <= 1e-10 * np.linalg.norm(y)


def test_breakpoint_derivative_products_match_finite_differences():
    q, dq, ddq = _smooth_states(n=60, seed=7)
    reg = TorqueRegression(q, dq, ddq)
    rng = np.random.default_rng(8)
    bs = _random_breakpoints(rng, 6)
    c = rng.normal(size=reg.n_linear)
    r = rng.normal(size=3 * q.shape[0])
    der = reg.derivatives(bs)
    dAc, dATr = der.dA_c(c), der.dAT_r(r)
    assert dAc.shape == (3 * q.shape[0], 18) and dATr.shape == (172, 18)
    flat = np.concatenate(bs)
    h = 1e-7
    for k in range(18):
        e = np.zeros(18)
        e[k] = h
        dA = (
            reg.matrix(list((flat + e).reshape(6, 3))) - reg.matrix(list((flat - e).reshape(6, 3)))
        ) / (2 * h)
        scale = np.abs(dA @ c).max() + 1.0
        np.testing.assert_allclose(dAc[:, k], dA @ c, atol=1e-5 * scale)
        np.testing.assert_allclose(dATr[:, k], dA.T @ r, atol=1e-5 * (np.abs(dA.T @ r).max() + 1))


def test_stack_round_trip_and_row_order():
    tau = np.arange(12.0).reshape(4, 3)
    y = stack_torques(tau)
    np.testing.assert_array_equal(y[:4], tau[:, 0])
    np.testing.assert_array_equal(unstack_torques(y), tau)


def test_bad_inputs_are_named():
    q, dq, ddq = _smooth_states(n=10)
    with pytest.raises(ValueError, match="same shape"):
        TorqueRegression(q, dq[:5], ddq)
    q_const = q.copy()
    q_const[:, 0] = 0.3
    with pytest.raises(ValueError, match="range of phi"):
        TorqueRegression(q_const, dq, ddq)
    reg = TorqueRegression(q, dq, ddq)
    with pytest.raises(ValueError, match="one array per partition"):
        reg.matrix([np.array([0.2, 0.5, 0.7])])
    with pytest.raises(ValueError, match=r"D22\(phi\)"):
        reg.matrix([np.array([0.2, 0.5, 0.7])] + [np.array([0.5])] * 5)
    with pytest.raises(ValueError, match="index"):
        Entry("D31", (2, 0), ())


def test_three_memberships_structure():
    q, dq, ddq = _smooth_states(n=30)
    reg = TorqueRegression(q, dq, ddq, memberships=3)
    assert reg.n_linear == 2 + 2 * 3 * 2 + 2 * 9 * 3
    assert reg.matrix([np.array([0.5])] * 6).shape == (90, reg.n_linear)


def test_memberships_shared_between_matrix_and_derivatives_at_the_same_breakpoints(monkeypatch):
    """A then its breakpoint derivatives at the same point compute each partition's memberships
    once, with the same results as a regression that computes everything afresh; other
    breakpoints, another structure or a pickled copy never reuse stale memberships."""
    import pickle

    import problems.quadrotor.fuzzy.partitions as fuzzy  # the Zadeh family's memberships

    q, dq, ddq = _smooth_states(n=50, seed=3)
    rng = np.random.default_rng(4)
    bs1, bs2 = _random_breakpoints(rng, 6), _random_breakpoints(rng, 6)
    c = rng.normal(size=172)
    fresh = {}
    for name, bs in (("1", bs1), ("2", bs2)):
        reg = TorqueRegression(q, dq, ddq)
        fresh["A" + name] = reg.matrix(bs)
        reg = TorqueRegression(q, dq, ddq)
        fresh["D" + name] = reg.derivatives(bs).dA_c(c)
    calls = []
    real = fuzzy.memberships_at
    monkeypatch.setattr(fuzzy, "memberships_at", lambda x, b: calls.append(1) or real(x, b))
    reg = TorqueRegression(q, dq, ddq)
    np.testing.assert_array_equal(reg.matrix(bs1), fresh["A1"])
    assert len(calls) == 6
    np.testing.assert_array_equal(reg.derivatives(bs1).dA_c(c), fresh["D1"])
    assert len(calls) == 6  # shared
    np.testing.assert_array_equal(reg.derivatives(bs2).dA_c(c), fresh["D2"])
    assert len(calls) == 12
    moved = [b.copy() for b in bs2]
    moved[3][1] = np.nextafter(moved[3][1], 1.0)  # one breakpoint one ulp away: recomputed
    reg.matrix(moved)
    assert len(calls) == 13
    copy = pickle.loads(pickle.dumps(reg))
    assert copy._membership_cache == {}
    np.testing.assert_array_equal(copy.matrix(bs1), fresh["A1"])
    three = reg.with_structure(3)
    assert three._membership_cache == {} and reg._membership_cache
    mu = reg._memberships(0, reg.x[:, reg.partitions[0][1]], bs1[0])[0]
    with pytest.raises(ValueError):
        mu[0, 0] = 1.0  # shared arrays are read-only
