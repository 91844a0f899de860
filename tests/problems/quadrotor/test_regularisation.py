"""Tests of the regularised linear step against independent computations (quadrature, brute force)."""

import numpy as np
import pytest
import scipy.integrate

from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES, Entry
from problems.quadrotor.solve.regularisation import (
    Regulariser,
    augmented_weight,
    choose_lambda,
    column_scale,
    penalty_matrix,
)

K = 4


def _local(c: np.ndarray, rule: int, d: int) -> np.ndarray:
    return c[rule * (d + 1) : (rule + 1) * (d + 1)]


def test_smooth_penalty_null_space_is_one_global_linear_model_per_entry():
    L = penalty_matrix("smooth", PAPER_ENTRIES, K)
    rng = np.random.default_rng(0)
    c = []
    for e in PAPER_ENTRIES:
        d = len(e.inputs)
        c.append(rng.normal(size=1) if d == 0 else np.tile(rng.normal(size=d + 1), K**d))
    assert np.allclose(L @ np.concatenate(c), 0.0, atol=1e-12)
    # and nothing else: the null space has dimension 2 constants + 2 + 2 + 3 + 3
    s = np.linalg.svd(L, compute_uv=False)
    assert L.shape[1] - int(np.sum(s > 1e-10)) == 12


def test_smooth_penalty_is_the_mean_square_difference_of_neighbouring_local_models_1d():
    e = Entry("D22", (1, 1), (0,))
    L = penalty_matrix("smooth", [e], K)
    rng = np.random.default_rng(1)
    c = rng.normal(size=2 * K)
    expected = 0.0
    for r in range(K - 1):
        dc = _local(c, r + 1, 1) - _local(c, r, 1)
        expected += scipy.integrate.quad(lambda x, dc=dc: (dc[0] + dc[1] * x) ** 2, 0, 1)[0]
    assert np.linalg.norm(L @ c) ** 2 == pytest.approx(expected, rel=1e-10)


def test_smooth_penalty_is_the_mean_square_difference_of_neighbouring_local_models_2d():
    e = Entry("D23", (1, 2), (0, 1))
    L = penalty_matrix("smooth", [e], K)
    rng = np.random.default_rng(2)
    c = rng.normal(size=3 * K * K)
    expected = 0.0
    for i in range(K):
        for j in range(K):
            here = i * K + j
            for nxt in ([(i + 1) * K + j] if i + 1 < K else []) + (
                [i * K + j + 1] if j + 1 < K else []
            ):
                dc = _local(c, nxt, 2) - _local(c, here, 2)
                expected += scipy.integrate.dblquad(
                    lambda y, x, dc=dc: (dc[0] + dc[1] * x + dc[2] * y) ** 2, 0, 1, 0, 1
                )[0]
    assert np.linalg.norm(L @ c) ** 2 == pytest.approx(expected, rel=1e-9)


def test_ridge_and_none_penalties():
    n = sum(e.n_linear(K) for e in PAPER_ENTRIES)
    assert np.array_equal(penalty_matrix("ridge", PAPER_ENTRIES, K), np.eye(n))
    assert penalty_matrix("none", PAPER_ENTRIES, K).shape == (0, n)
    with pytest.raises(ValueError, match="penalty must be one of smooth, ridge, none; got 'lasso'"):
        penalty_matrix("lasso", PAPER_ENTRIES, K)


def _problem(seed=0, M=60, P=12):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(M, P)) @ np.diag(np.logspace(0, -6, P))
    y = A @ rng.normal(size=P) + 0.01 * rng.normal(size=M)
    L = rng.normal(size=(P - 2, P))
    return A, y, L


def test_augmented_system_minimises_the_stated_objective():
    A, y, L = _problem()
    lam = 1e-3
    w = augmented_weight(A, lam)
    c = np.linalg.lstsq(np.vstack([A, w * L]), np.concatenate([y, np.zeros(len(L))]), rcond=None)[0]
    M = A.shape[0]
    s = np.trace(A.T @ A) / A.size
    assert s == pytest.approx(column_scale(A))
    # the gradient of ||A c - y||^2 / M + lam s ||L c||^2 vanishes at c
    grad = 2 * A.T @ (A @ c - y) / M + 2 * lam * s * L.T @ (L @ c)
    assert np.linalg.norm(grad) < 1e-10 * np.linalg.norm(2 * A.T @ y / M)


def test_lambda_by_gcv_matches_the_brute_force_hat_matrix():
    A, y, L = _problem(3)
    lams = (1e-8, 1e-6, 1e-4, 1e-2, 1.0)
    chosen, scores = choose_lambda(A, y, L, lams)
    M = A.shape[0]
    brute = []
    for lam in lams:
        w = augmented_weight(A, lam)
        H = A @ np.linalg.solve(A.T @ A + w**2 * L.T @ L, A.T)
        r = y - H @ y
        brute.append(M * (r @ r) / (M - np.trace(H)) ** 2)
    np.testing.assert_allclose(scores, brute, rtol=1e-6)
    assert chosen == lams[int(np.argmin(brute))]


def test_lambda_by_selection_error_matches_explicit_fits():
    A, y, L = _problem(4, M=80)
    Af, yf, As, ys = A[:60], y[:60], A[60:], y[60:]
    lams = (1e-8, 1e-5, 1e-2)
    chosen, scores = choose_lambda(Af, yf, L, lams, As, ys)
    for lam, score in zip(lams, scores, strict=True):
        w = augmented_weight(Af, lam)
        c = np.linalg.lstsq(
            np.vstack([Af, w * L]), np.concatenate([yf, np.zeros(len(L))]), rcond=None
        )[0]
        assert score == pytest.approx(float(np.sum((As @ c - ys) ** 2)), rel=1e-6)
    assert chosen == lams[int(np.argmin(scores))]


def test_regulariser_validates():
    with pytest.raises(
        ValueError, match="lambdas must be a non-empty sequence of positive numbers"
    ):
        Regulariser("smooth", (1e-3, -1.0))
    with pytest.raises(ValueError, match="penalty must be one of"):
        Regulariser("l1")
    assert Regulariser("ridge", 1e-3).lambdas == (1e-3,)
