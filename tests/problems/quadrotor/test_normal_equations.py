"""The normal-equation linear step of the generalising evaluation, against brute-force lstsq."""

import numpy as np
import pytest
from jacobian_check import central_differences

from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.scoring.generalising import (
    PenalisedSystem,
    SplitData,
    evaluate_generalising,
)
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.linear import LinearSolution
from problems.quadrotor.solve.normal_equations import NormalSolution, solve_penalised
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.regularisation import Regulariser, augmented_weight, choose_lambda_cv

K = 3  # small systems, fast tests


@pytest.fixture(scope="module")
def flight(noisy_flight):
    return noisy_flight


@pytest.fixture(scope="module")
def fold_data(flight):
    return SplitData(*flight, HoldoutSplit("folds", blocks=5, guard=0.2), Regulariser(), K)


@pytest.fixture(scope="module")
def block_data(flight):
    split = HoldoutSplit("blocks", blocks=6, fraction=1 / 3, guard=0.2)
    return SplitData(*flight, split, Regulariser(), K)


@pytest.fixture(scope="module")
def gcv_data(flight):
    return SplitData(*flight, None, Regulariser(), K)


def _bs(genes):
    return list(breakpoints(np.asarray(genes, dtype=float).reshape(-1, K - 1)))


def _lstsq(A, y, W):
    return np.linalg.lstsq(np.vstack([A, W]), np.concatenate([y, np.zeros(len(W))]), rcond=None)[0]


def test_normal_solution_is_the_regularised_least_squares_solution(fold_data):
    bs = _bs(np.random.default_rng(0).integers(1, 65536, fold_data.n_genes))
    A, y = fold_data.full.matrix(bs), fold_data.full.y
    W = augmented_weight(A, 1e-3) * fold_data.L
    sol = NormalSolution(A, y, W)
    c = _lstsq(A, y, W)
    np.testing.assert_allclose(sol.c, c, rtol=1e-8, atol=1e-10 * np.abs(c).max())
    np.testing.assert_allclose(sol.residual, np.concatenate([y - A @ c, -W @ c]), atol=1e-10)
    assert sol.cost == pytest.approx(float(sol.residual @ sol.residual))
    s = np.linalg.svd(np.vstack([A, W]), compute_uv=False)
    assert sol.log10_cond == pytest.approx(np.log10(s[0] / s[-1]), abs=1e-6)
    assert sol.rank == A.shape[1]
    # a precomputed Gram matrix gives the same solution
    np.testing.assert_allclose(NormalSolution(A, y, W, gram=A.T @ A).c, sol.c, rtol=1e-12)


def test_ill_conditioned_systems_fall_back_to_the_qr_path():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(60, 5)) @ np.diag([1, 1, 1, 1e-5, 1e-9]) @ rng.normal(size=(5, 5))
    y = rng.normal(size=60)
    with pytest.raises(np.linalg.LinAlgError, match="ill-conditioned|positive definite"):
        NormalSolution(A, y, np.zeros((0, 5)))

    class System:  # the part of PenalisedSystem that solve_penalised uses
        data = type("Data", (), {"y": y})()
        penalty = np.zeros((0, 5))
        penalty_gram = np.zeros((5, 5))
        augment = staticmethod(lambda M: M)

    System.y = y
    sol = solve_penalised(A.copy(order="F"), System())
    assert isinstance(sol, LinearSolution)
    np.testing.assert_allclose(sol.c, np.linalg.pinv(A) @ y, rtol=1e-6)


@pytest.mark.parametrize("method", ["kaufman", "golub-pereyra"])
def test_projection_with_the_normal_solver_matches_the_qr_projection(fold_data, method):
    """Same residual norm and Jacobian model (J^T J, J^T r) as the QR path; Golub-Pereyra is the
    finite-difference derivative of the residual."""
    x = np.random.default_rng(2).uniform(0.2, 1.0, fold_data.n_genes)
    A = fold_data.full.matrix(_bs(x))
    system = PenalisedSystem(fold_data.full, augmented_weight(A, 1e-2) * fold_data.L)
    exact = method == "golub-pereyra"
    fast = Projection(
        system, method, solver=lambda b: NormalSolution(system.data.matrix(b), system.data.y,
                                                        system.penalty, exact)
    )  # fmt: skip
    ref = Projection(system, method, rotate=False)
    r, r_ref = fast.fun(x), ref.fun(x)
    np.testing.assert_allclose(r, r_ref, atol=1e-9 * np.abs(r_ref).max())
    J, J_ref = fast.jac(x), ref.jac(x)
    np.testing.assert_allclose(J, J_ref, atol=1e-7 * np.abs(J_ref).max())
    if exact:
        fd = central_differences(fast.fun, x)
        np.testing.assert_allclose(J, fd, atol=1e-6 * np.abs(fd).max())


def test_cross_validation_by_normal_equations_is_brute_force_cross_validation(fold_data):
    bs = _bs(np.random.default_rng(6).integers(1, 65536, fold_data.n_genes))
    A, y, L = fold_data.full.matrix(bs), fold_data.full.y, fold_data.L
    lambdas = fold_data.regulariser.lambdas
    lam, scores, r_best, gram = choose_lambda_cv(A, y, L.T @ L, lambdas, fold_data.folds)
    s = np.mean(A**2)
    brute = []
    for lam_i in lambdas:
        r = np.empty_like(y)
        for held, excluded in fold_data.folds:
            keep = np.setdiff1d(np.arange(y.size), excluded)
            c = _lstsq(A[keep], y[keep], np.sqrt(keep.size * s * lam_i) * L)
            r[held] = A[held] @ c - y[held]
        brute.append(r)
    np.testing.assert_allclose(scores, [np.mean(r**2) for r in brute], rtol=1e-6)
    best = int(np.argmin([np.mean(r**2) for r in brute]))
    assert lam == lambdas[best]
    np.testing.assert_allclose(r_best, brute[best], atol=1e-6 * np.abs(y).max())
    np.testing.assert_allclose(gram, A.T @ A, rtol=1e-12, atol=1e-12 * np.abs(A.T @ A).max())


@pytest.mark.parametrize("which", ["fold_data", "block_data", "gcv_data"])
def test_evaluation_agrees_with_the_qr_evaluation(which, request):
    """Same objectives (to the accuracy of the normal equations), strength and refined genes."""
    data = request.getfixturevalue(which)
    rng = np.random.default_rng(3)
    for _ in range(3):
        genes = rng.integers(1, 65536, data.n_genes)
        ref = evaluate_generalising(genes, data, max_nfev=3, linear="qr")
        ev = evaluate_generalising(genes, data, max_nfev=3, linear="normal")
        np.testing.assert_allclose(ev.start_objectives, ref.start_objectives, rtol=1e-7)
        np.testing.assert_allclose(ev.objectives, ref.objectives, rtol=1e-7)
        assert ev.regularisation == ref.regularisation
        np.testing.assert_array_equal(ev.genes, ref.genes)
        np.testing.assert_allclose(ev.c, ref.c, rtol=1e-6, atol=1e-9 * np.abs(ref.c).max())
    zero = np.zeros(data.n_genes, dtype=np.int64)
    assert "all-zero" in evaluate_generalising(zero, data).reason
    with pytest.raises(ValueError, match="linear must be one of normal, qr"):
        evaluate_generalising(genes, data, linear="lu")
