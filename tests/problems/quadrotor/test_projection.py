"""The variable-projection objective of the refinement, in the partition parameters a."""

import numpy as np

from problems.quadrotor.fuzzy import breakpoints_jacobian
from problems.quadrotor.projection import Projection


def test_refinement_jacobian_in_a_matches_finite_differences(excited):
    rng = np.random.default_rng(3)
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
