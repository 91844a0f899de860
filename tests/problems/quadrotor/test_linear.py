"""QR/SVD least squares and the projected (variable-projection) Jacobian."""

import numpy as np
import pytest

from problems.quadrotor.solve.linear import projected_jacobian, solve_linear


def test_solve_linear_is_minimum_norm_on_rank_deficient_matrix():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(40, 6)) @ np.diag([1, 1, 1, 1, 0, 0]) @ rng.normal(size=(6, 6))
    y = rng.normal(size=40)
    sol = solve_linear(A, y)
    np.testing.assert_allclose(sol.c, np.linalg.pinv(A) @ y, atol=1e-10)
    assert sol.rank == 4
    assert sol.log10_cond > 12
    np.testing.assert_allclose(sol.residual, y - A @ np.linalg.pinv(A) @ y, atol=1e-10)
    U = sol.range_basis()
    np.testing.assert_allclose(U.T @ U, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(U @ (U.T @ A), A, atol=1e-10)
    full = rng.normal(size=(30, 5))
    sol = solve_linear(full, y[:30])
    np.testing.assert_allclose(sol.s, np.linalg.svd(full, compute_uv=False), rtol=1e-12)
    s = np.linalg.svd(full, compute_uv=False)
    assert sol.log10_cond == pytest.approx(np.log10(s[0] / s[-1]))
    with pytest.raises(ValueError, match="rows"):
        solve_linear(full.T, y[:5])


def test_fast_solution_has_the_exact_residual_and_kaufman_jacobian(paper_data):
    reg, y = paper_data.regression, paper_data.y
    bs = [np.array([0.2, 0.5, 0.7])] * 6
    exact = solve_linear(reg.matrix(bs), y)
    fast = solve_linear(reg.matrix(bs), y, exact=False, overwrite_a=True)
    assert exact.rank == fast.rank < reg.n_linear  # equal inertias: rank-deficient A
    np.testing.assert_allclose(fast.residual, exact.residual, atol=1e-9 * np.abs(y).max())
    der = reg.derivatives(bs)
    Jf = projected_jacobian(der.dA_c(fast.c), der.dAT_r(fast.residual), fast, "kaufman")
    Je = projected_jacobian(der.dA_c(exact.c), der.dAT_r(exact.residual), exact, "kaufman")
    # a basic and the minimum-norm solution differ by a null vector z of A, and
    # (I - P) dA z = 0: the Kaufman Jacobians agree
    np.testing.assert_allclose(Jf, Je, atol=1e-6 * np.abs(Je).max())
    assert np.linalg.norm(fast.c) > np.linalg.norm(exact.c)
    with pytest.raises(ValueError, match="exact"):
        projected_jacobian(der.dA_c(fast.c), der.dAT_r(fast.residual), fast)


def test_vp_jacobian_matches_finite_differences(excited):
    reg, y = excited.regression, excited.y
    rng = np.random.default_rng(2)
    bs = [np.sort(rng.uniform(0.1, 0.9, 3)) for _ in range(6)]
    sol = solve_linear(reg.matrix(bs), y)
    der = reg.derivatives(bs)
    J = projected_jacobian(der.dA_c(sol.c), der.dAT_r(sol.residual), sol)
    JK = projected_jacobian(der.dA_c(sol.c), der.dAT_r(sol.residual), sol, "kaufman")
    flat = np.concatenate(bs)
    h = 1e-6
    fd = np.empty_like(J)
    for k in range(flat.size):
        e = np.zeros(flat.size)
        e[k] = h
        rp = solve_linear(reg.matrix(list((flat + e).reshape(6, 3))), y).residual
        rm = solve_linear(reg.matrix(list((flat - e).reshape(6, 3))), y).residual
        fd[:, k] = (rp - rm) / (2 * h)
    scale = np.abs(fd).max()
    # (the FD has O(h) errors where a perturbed breakpoint moves an interval midpoint past
    # a sample: the second derivative of the z-function jumps there)
    np.testing.assert_allclose(J, fd, atol=1e-4 * scale)
    # Kaufman drops the second term: a different (approximate) Jacobian
    assert np.abs(JK - fd).max() > 1e-2 * scale


def test_blocked_qr_is_a_qr_factorisation_and_gives_the_same_solution():
    from problems.quadrotor.solve.linear import HouseholderQR

    rng = np.random.default_rng(4)
    A = rng.normal(size=(90, 40))
    for blocked in (False, True):
        qr = HouseholderQR(np.asfortranarray(A), blocked=blocked)
        # Q^T A = [R; 0] and Q is orthogonal
        QtA = qr.apply_qt(np.asfortranarray(A))
        np.testing.assert_allclose(QtA[:40], qr.R, atol=1e-12)
        np.testing.assert_allclose(QtA[40:], 0, atol=1e-12)
        X = rng.normal(size=(40, 3))
        np.testing.assert_allclose(np.linalg.norm(qr.apply_q(X), axis=0), np.linalg.norm(X, axis=0))
        np.testing.assert_allclose(np.abs(qr.R), np.abs(np.linalg.qr(A, mode="r")), atol=1e-12)
    # rank-deficient: the minimum-norm solution and residual, as with geqrf
    B = rng.normal(size=(60, 7)) @ np.diag([1, 1, 1, 1, 1, 0, 0]) @ rng.normal(size=(7, 7))
    y = rng.normal(size=60)
    for exact in (True, False):
        sol = solve_linear(B, y, exact=exact, blocked=True)
        assert sol.rank == 5
        np.testing.assert_allclose(B @ sol.c, B @ np.linalg.pinv(B) @ y, atol=1e-10)
        np.testing.assert_allclose(sol.residual, y - B @ np.linalg.pinv(B) @ y, atol=1e-10)
    np.testing.assert_allclose(
        solve_linear(B, y, blocked=True).c, np.linalg.pinv(B) @ y, atol=1e-10
    )


def test_residual_is_computed_on_first_use_and_matches_the_rotated_one():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(50, 6))
    y = rng.normal(size=50)
    sol = solve_linear(np.asfortranarray(A), y, overwrite_a=True)
    rot = sol.rotated_residual()
    assert np.linalg.norm(rot) == pytest.approx(np.linalg.norm(sol.residual))
    np.testing.assert_allclose(sol.residual, y - A @ np.linalg.lstsq(A, y, rcond=None)[0])
    assert sol.cost == pytest.approx(float(sol.residual @ sol.residual))
