"""The cross-validation's early-stopping strength search against the exhaustive one and lstsq."""

import pickle

import numpy as np
import pytest

from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.scoring.generalising import SplitData, evaluate_generalising
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.regularisation import FoldPlan, Regulariser, choose_lambda_cv

K = 3  # small systems, fast tests


@pytest.fixture(scope="module")
def data(noisy_flight):
    return SplitData(*noisy_flight, HoldoutSplit(), Regulariser("smooth"), memberships=K)


def _system(data, seed):
    genes = np.random.default_rng(seed).integers(1, 65536, data.n_genes)
    bs = list(breakpoints(np.asarray(genes, dtype=float).reshape(-1, K - 1)))
    return data.full.matrix(bs), data.full.y


def _brute_force(A, y, L, lambdas, folds):
    """Every fold fitted by lstsq of the augmented system ``[A; w L]``, at every strength:
    per strength the ``(M,)`` held-out residuals."""
    s = np.mean(A**2)
    out = []
    for lam in lambdas:
        r = np.empty_like(y)
        for held, excluded in folds:
            keep = np.setdiff1d(np.arange(y.size), excluded)
            aug = np.vstack([A[keep], np.sqrt(keep.size * s * lam) * L])
            rhs = np.concatenate([y[keep], np.zeros(L.shape[0])])
            c = np.linalg.lstsq(aug, rhs, rcond=None)[0]
            r[held] = A[held] @ c - y[held]
        out.append(r)
    return out


def test_the_early_stopping_search_is_brute_force_cross_validation(data):
    A, y = _system(data, 6)
    lambdas = data.regulariser.lambdas
    lam, scores, r_best, gram = choose_lambda_cv(A, y, data.S, lambdas, data.folds, False)
    brute = _brute_force(A, y, data.L, lambdas, data.folds)
    mse = np.array([np.mean(r**2) for r in brute])
    best = int(np.argmin(mse))
    assert lam == lambdas[best]
    np.testing.assert_allclose(r_best, brute[best], atol=1e-6 * np.abs(y).max())
    done = ~np.isnan(scores)
    np.testing.assert_allclose(scores[done], mse[done], rtol=1e-6)
    # a strength the search stopped early is one whose full score is worse than the chosen one
    assert np.all(mse[~done] > mse[best])
    np.testing.assert_allclose(gram, A.T @ A, rtol=1e-12, atol=1e-12 * np.abs(A.T @ A).max())


def _same(a, b):
    lam_a, scores_a, r_a, gram_a = a
    lam_b, scores_b, r_b, gram_b = b
    assert lam_a == lam_b
    assert np.array_equal(r_a, r_b)  # bit for bit
    assert np.array_equal(gram_a, gram_b)
    done = ~np.isnan(scores_b)
    assert np.array_equal(scores_a[done], scores_b[done])
    chosen = np.min(scores_a)
    assert np.all(scores_a[~done] > chosen)


def test_the_early_stopping_search_is_bit_identical_to_the_exhaustive_one_in_any_fold_order(data):
    lambdas = data.regulariser.lambdas
    plan = FoldPlan(data.folds, data.full.y.size)
    rng = np.random.default_rng(0)
    stopped = 0
    for seed in range(12):
        A, y = _system(data, seed)
        full = choose_lambda_cv(A, y, data.S, lambdas, plan)
        plan.priority = rng.permutation(len(data.folds))
        fast = choose_lambda_cv(A, y, data.S, lambdas, plan, all_scores=False)
        _same(full, fast)
        stopped += int(np.isnan(fast[1]).sum())
    assert stopped > 0  # the search did stop some strengths early


def test_the_fold_order_hint_follows_the_chosen_strengths_errors(data):
    A, y = _system(data, 3)
    plan = FoldPlan(data.folds, y.size)
    lam, _, r, _ = choose_lambda_cv(A, y, data.S, data.regulariser.lambdas, plan, False)
    share = [float(np.sum(r[held] ** 2)) for held, _ in data.folds]
    assert sorted(plan.priority.tolist()) == list(range(len(data.folds)))
    assert share[plan.priority[0]] == max(share)
    assert np.all(np.diff(np.array(share)[plan.priority]) <= 0)
    copy = pickle.loads(pickle.dumps(plan))  # a copy starts without the hint
    assert np.array_equal(copy.priority, np.arange(len(data.folds)))


def test_strengths_whose_fold_matrices_are_not_positive_definite_are_never_chosen(data):
    """An indefinite ``S`` makes the strongest strengths fail: both searches agree on the rest;
    when every strength fails both return the last one's residuals."""
    A, y = _system(data, 1)
    P = A.shape[1]
    S = np.eye(P)
    S[-1, -1] = -1.0
    lambdas = tuple(10.0**k for k in range(-8, 3))
    plan = FoldPlan(data.folds, y.size)
    full = choose_lambda_cv(A, y, S, lambdas, plan)
    assert np.isinf(full[1]).any() and np.isfinite(full[1]).any()
    fast = choose_lambda_cv(A, y, S, lambdas, plan, all_scores=False)
    _same(full, fast)
    assert np.all(np.isinf(fast[1][np.isinf(full[1])]) | np.isnan(fast[1][np.isinf(full[1])]))
    none = tuple(10.0**k for k in range(3, 6))  # every one fails
    full = choose_lambda_cv(A, y, S, none, plan)
    assert np.all(np.isinf(full[1]))
    fast = choose_lambda_cv(A, y, S, none, plan, all_scores=False)
    assert fast[0] == full[0] == none[-1]
    assert np.array_equal(fast[2], full[2]) and np.all(np.isinf(fast[1]))


def test_the_evaluation_is_the_same_with_either_search(data):
    rng = np.random.default_rng(5)
    for _ in range(4):
        g = rng.integers(1, 65536, data.n_genes)
        ev, ref = evaluate_generalising(g, data), evaluate_generalising(g, data, all_scores=True)
        assert np.array_equal(ev.objectives, ref.objectives)
        assert np.array_equal(ev.genes, ref.genes)
        assert ev.regularisation == ref.regularisation


def test_a_bound_stops_the_search_only_where_no_strength_beats_it(data):
    lambdas = data.regulariser.lambdas
    plan = FoldPlan(data.folds, data.full.y.size)
    for seed in (2, 7):
        A, y = _system(data, seed)
        full = choose_lambda_cv(A, y, data.S, lambdas, plan)
        best = float(np.min(full[1]))
        beaten = choose_lambda_cv(A, y, data.S, lambdas, plan, False, above=best * 1.001)
        _same(full, beaten)
        lam, scores, residual, gram = choose_lambda_cv(
            A, y, data.S, lambdas, plan, False, above=best * 0.999
        )
        assert np.isnan(lam) and residual is None
        assert np.all(np.isnan(scores) | np.isinf(scores))
        assert np.array_equal(gram, full[3])


def test_the_benchmark_counts_fewer_fits_for_identical_results():
    from benchmarks.bench_cv_search import run

    row = run("paper", n_chromosomes=2, repeats=1)
    assert row["identical"]
    assert row["fits"][True] == row["candidates"] == 64
    assert 8 <= row["fits"][False] < row["fits"][True]


def test_a_non_finite_held_out_error_fails_the_strength_in_both_searches(data):
    A, y = _system(data, 4)
    y = y.copy()
    y[data.folds[0][0][0]] = np.nan  # one held-out torque of the first fold
    plan = FoldPlan(data.folds, y.size)
    lambdas = data.regulariser.lambdas
    full = choose_lambda_cv(A, y, data.S, lambdas, plan)
    fast = choose_lambda_cv(A, y, data.S, lambdas, plan, all_scores=False)
    assert np.all(np.isinf(full[1])) and np.all(np.isinf(fast[1]))
    assert fast[0] == full[0] == lambdas[-1]
    assert np.array_equal(fast[2], full[2], equal_nan=True)
