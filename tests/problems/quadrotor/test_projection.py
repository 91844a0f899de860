"""The variable-projection objective of the refinement, in the partition parameters a."""

import numpy as np

from problems.quadrotor.fuzzy.partitions import breakpoints_jacobian
from problems.quadrotor.solve.projection import Projection


def test_refinement_jacobian_in_a_matches_finite_differences(excited):
    rng = np.random.default_rng(0)
    x = rng.uniform(0.2, 1.0, 24)
    proj = Projection(excited, "golub-pereyra", rotate=False)
    J = proj.jac(x)
    h = 1e-6
    fd = np.column_stack(
        [(proj.fun(x + h * e) - proj.fun(x - h * e)) / (2 * h) for e in np.eye(24)]
    )
    # the rotated residual and Jacobian (what the refinement uses) are the same linear model
    for method in ("golub-pereyra", "kaufman"):
        rot = Projection(excited, method, rotate=True)
        plain = Projection(excited, method, rotate=False)
        Jr, rr, Jp, rp = rot.jac(x), rot.fun(x), plain.jac(x), plain.fun(x)
        np.testing.assert_allclose(rr @ rr, rp @ rp, rtol=1e-10)
        np.testing.assert_allclose(
            Jr.T @ Jr, Jp.T @ Jp, rtol=1e-8, atol=1e-10 * np.abs(Jp).max() ** 2
        )
        np.testing.assert_allclose(Jr.T @ rr, Jp.T @ rp, atol=1e-8 * np.abs(Jp.T @ rp).max())
    np.testing.assert_allclose(J, fd, atol=1e-4 * np.abs(fd).max())  # O(h) FD kinks, as above
    # chain rule block: b depends on ratios only, so each group's own a is a null direction
    for g in range(6):
        d = np.zeros(24)
        d[4 * g : 4 * g + 4] = x[4 * g : 4 * g + 4]
        np.testing.assert_allclose(J @ d, 0.0, atol=1e-8 * np.abs(J).max())
    np.testing.assert_allclose(breakpoints_jacobian(x[:4]) @ x[:4], 0.0, atol=1e-12)


def test_evaluation_budget_skips_only_the_jacobian_after_the_last_residual(excited):
    """With ``max_nfev`` the refinement's result is that of an unlimited projection, and a Jacobian
    asked for after the budget's last residual costs nothing (zeros of the residual's shape)."""
    import scipy.optimize

    from problems.quadrotor.fuzzy.genes import split_groups
    from problems.quadrotor.fuzzy.partitions import breakpoints
    from problems.quadrotor.solve.linear import solve_linear

    rng = np.random.default_rng(0)
    x0 = rng.uniform(0.2, 1.0, 24)
    bs = [breakpoints(a) for a in split_groups(x0, excited.group_sizes)]
    runs = {}
    for budget in (None, 4):
        proj = Projection(excited, "kaufman")
        sol = solve_linear(excited.matrix(bs), excited.y)
        proj.start_at(x0, sol, budget)
        calls = []
        jac = proj.jac
        res = scipy.optimize.least_squares(
            proj.fun,
            x0,
            jac=lambda x, jac=jac, calls=calls, proj=proj: calls.append(proj.nfev) or jac(x),
            bounds=(0.0, np.inf),
            max_nfev=4,
            x_scale="jac",
        )
        runs[budget] = (proj, res, calls)
    (full, res_full, calls_full), (cut, res_cut, calls_cut) = runs[None], runs[4]
    assert calls_full == calls_cut and res_full.nfev == res_cut.nfev == 4
    assert calls_cut[-1] == 4  # the last step was accepted: its Jacobian was asked for
    np.testing.assert_array_equal(cut.best_x, full.best_x)
    assert cut.best_cost == full.best_cost < sol.cost
    np.testing.assert_array_equal(res_cut.x, res_full.x)
    assert not np.any(res_cut.jac) and np.any(res_full.jac)
    assert res_cut.jac.shape == res_full.jac.shape
