"""Tests of the generalising evaluation: hold-out objectives of a regularised fit, its analytic
refinement Jacobian, and the refit of the final model, against independent computations."""

import pickle

import numpy as np
import pytest
from jacobian_check import central_differences

from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring.evaluation import WORST_OBJECTIVES
from problems.quadrotor.scoring.generalising import (
    HOLDOUT_OBJECTIVE_NAMES,
    PenalisedSystem,
    SplitData,
    evaluate_generalising,
    refit_model,
)
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.projection import Projection
from problems.quadrotor.solve.regularisation import Regulariser, augmented_weight

K = 3  # 3 memberships per partition: small systems, fast tests


@pytest.fixture(scope="module")
def flight():
    df = simulate_dataset(
        "excitation", dt=0.05, duration=12.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    return dataset_arrays(df)


@pytest.fixture(scope="module")
def split_data(flight):
    return SplitData(
        *flight, HoldoutSplit("blocks", blocks=6, fraction=1 / 3, guard=0.2), Regulariser(), K
    )


@pytest.fixture(scope="module")
def fold_data(flight):
    return SplitData(*flight, HoldoutSplit("folds", blocks=5, guard=0.2), Regulariser(), K)


def _genes(rng, n):
    return rng.integers(1, 65536, n)


def _lstsq_fit(A, y, L, lam):
    w = augmented_weight(A, lam)
    Aa = np.vstack([A, w * L])
    return np.linalg.lstsq(Aa, np.concatenate([y, np.zeros(L.shape[0])]), rcond=None)[0]


def test_objectives_are_the_selection_errors_of_the_regularised_fit(split_data):
    rng = np.random.default_rng(0)
    for _ in range(3):
        genes = _genes(rng, split_data.n_genes)
        ev = evaluate_generalising(genes, split_data, refine=False)
        assert ev.regularisation in split_data.regulariser.lambdas
        bs = list(breakpoints(genes.reshape(-1, K - 1).astype(float)))
        c = _lstsq_fit(split_data.fit.matrix(bs), split_data.fit.y, split_data.L, ev.regularisation)
        r = split_data.selection.y - split_data.selection.matrix(bs) @ c
        np.testing.assert_allclose(ev.objectives[:2], [np.mean(r**2), np.max(np.abs(r))], rtol=1e-7)
        np.testing.assert_allclose(ev.c, c, rtol=1e-6, atol=1e-9)
        # the chosen strength is the best of the grid on the selection part (brute force)
        errors = []
        for lam in split_data.regulariser.lambdas:
            c_l = _lstsq_fit(split_data.fit.matrix(bs), split_data.fit.y, split_data.L, lam)
            errors.append(
                np.sum((split_data.selection.y - split_data.selection.matrix(bs) @ c_l) ** 2)
            )
        assert ev.regularisation == split_data.regulariser.lambdas[int(np.argmin(errors))]


def _brute_cross_validation(data, genes, lam):
    """``(mean square, held-out residuals)`` of every fold's lstsq fit at strength ``lam``."""
    bs = list(breakpoints(np.asarray(genes).reshape(-1, K - 1).astype(float)))
    A, y, L = data.full.matrix(bs), data.full.y, data.L
    s = np.mean(A**2)
    r = np.empty_like(y)
    for held, excluded in data.folds:
        keep = np.setdiff1d(np.arange(y.size), excluded)
        w = np.sqrt(keep.size * s * lam)
        c = np.linalg.lstsq(
            np.vstack([A[keep], w * L]), np.concatenate([y[keep], np.zeros(len(L))]), rcond=None
        )[0]
        r[held] = A[held] @ c - y[held]
    return float(np.mean(r**2)), r


def test_cross_validation_objectives_are_brute_force_fold_fits(fold_data):
    """Each block predicted by the regularised fit on the samples outside it and its guard."""
    genes = _genes(np.random.default_rng(6), fold_data.n_genes)
    ev = evaluate_generalising(genes, fold_data, refine=False)
    best = None
    for lam in fold_data.regulariser.lambdas:
        score, r = _brute_cross_validation(fold_data, genes, lam)
        if best is None or score < best[0]:
            best = (score, lam, r)
    assert ev.regularisation == best[1]
    np.testing.assert_allclose(ev.objectives[:2], [best[0], np.max(np.abs(best[2]))], rtol=1e-6)
    # the consequents are those of the regularised fit on all the training data
    bs = list(breakpoints(genes.reshape(-1, K - 1).astype(float)))
    A, y, L = fold_data.full.matrix(bs), fold_data.full.y, fold_data.L
    np.testing.assert_allclose(ev.c, _lstsq_fit(A, y, L, ev.regularisation), rtol=1e-6, atol=1e-9)


def test_parts_are_disjoint_and_share_the_training_ranges(flight, split_data):
    t = flight[0]
    fit_idx, sel_idx = split_data.split.indices(t)
    assert np.intersect1d(fit_idx, sel_idx).size == 0
    np.testing.assert_array_equal(
        split_data.fit.regression.ranges, split_data.full.regression.ranges
    )
    np.testing.assert_array_equal(
        split_data.selection.regression.ranges, split_data.full.regression.ranges
    )
    assert split_data.fit.regression.n_samples == fit_idx.size


@pytest.mark.parametrize("lam", [1e-6, 1e-2])
def test_regularised_refinement_jacobian_matches_finite_differences(split_data, lam):
    """Golub-Pereyra on the augmented system [A(b); w L] is the exact derivative of its
    projected residual (L does not depend on the breakpoints)."""
    rng = np.random.default_rng(1)
    x = rng.uniform(0.2, 1.0, split_data.n_genes)
    bs = list(breakpoints(x.reshape(-1, K - 1)))
    w = augmented_weight(split_data.fit.matrix(bs), lam)
    system = PenalisedSystem(split_data.fit, w * split_data.L)
    proj = Projection(system, "golub-pereyra", rotate=False)
    J = proj.jac(x)
    fd = central_differences(proj.fun, x)
    scale = np.abs(fd).max()
    np.testing.assert_allclose(J, fd, atol=1e-6 * scale)
    # the penalty rows take part: the residual has them, and so does its derivative
    assert proj.fun(x).shape[0] == split_data.fit.y.shape[0] + split_data.L.shape[0]
    assert np.abs(J[split_data.fit.y.shape[0] :]).max() > 1e-8 * scale


@pytest.mark.parametrize("which", ["split_data", "fold_data"])
def test_refinement_is_kept_only_when_it_lowers_the_selection_error(which, request):
    """The refined genes are scored like any chromosome (a fresh evaluation of them gives the
    same objectives) and kept only if their held-out error is lower than the start's."""
    data = request.getfixturevalue(which)
    rng = np.random.default_rng(2)
    refined = 0
    for _ in range(4):
        genes = _genes(rng, data.n_genes)
        start = evaluate_generalising(genes, data, refine=False)
        ev = evaluate_generalising(genes, data, refine=True, max_nfev=6)
        assert ev.objectives[0] <= start.objectives[0]
        np.testing.assert_array_equal(ev.start_objectives, start.objectives)
        if not ev.refined:
            np.testing.assert_array_equal(ev.genes, genes)
            continue
        refined += 1
        again = evaluate_generalising(ev.genes, data, refine=False)
        np.testing.assert_array_equal(again.objectives, ev.objectives)
        assert again.regularisation == ev.regularisation
        if data.folds is not None:  # and that score is the brute-force cross-validation's
            score, _ = _brute_cross_validation(data, ev.genes, ev.regularisation)
            np.testing.assert_allclose(ev.objectives[0], score, rtol=1e-6)
    assert refined > 0


def test_a_refined_point_that_would_be_rejected_skips_its_final_solve(fold_data, monkeypatch):
    """With cross-validation the refined point's held-out error is known before its final solve
    (the one with the cross-validation's Gram matrix and the exact condition number): a point
    that the acceptance rule rejects skips it, one that it keeps gets it."""
    import problems.quadrotor.scoring.generalising as generalising

    final_solves = []
    real = generalising.solve_penalised

    def counted(*args, **kwargs):
        if kwargs.get("gram") is not None:  # the start's and the refined point's fits
            final_solves.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(generalising, "solve_penalised", counted)
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(12):
        genes = _genes(rng, fold_data.n_genes)
        start = evaluate_generalising(genes, fold_data, refine=False)
        final_solves.clear()
        ev = evaluate_generalising(genes, fold_data, refine=True, max_nfev=4)
        if ev.refined:
            assert ev.objectives[0] < start.objectives[0]
            assert len(final_solves) == 2
        else:
            np.testing.assert_array_equal(ev.objectives, start.objectives)
            assert len(final_solves) == 1
        seen.add(ev.refined)
    assert seen == {True, False}  # both branches ran


def test_refit_uses_all_the_training_data(split_data):
    rng = np.random.default_rng(3)
    genes = _genes(rng, split_data.n_genes)
    lam = 1e-4
    model = refit_model(genes, split_data, lam)
    bs = list(breakpoints(genes.reshape(-1, K - 1).astype(float)))
    c = _lstsq_fit(split_data.full.matrix(bs), split_data.full.y, split_data.L, lam)
    np.testing.assert_allclose(model.consequents, c, rtol=1e-6, atol=1e-9)
    assert model.provenance["regularisation"] == {"penalty": "smooth", "lambda": lam}


def test_without_a_split_the_strength_is_chosen_by_gcv_and_the_errors_are_training_errors(flight):
    data = SplitData(*flight, None, Regulariser(), K)
    rng = np.random.default_rng(4)
    genes = _genes(rng, data.n_genes)
    ev = evaluate_generalising(genes, data, refine=False)
    bs = list(breakpoints(genes.reshape(-1, K - 1).astype(float)))
    c = _lstsq_fit(data.full.matrix(bs), data.full.y, data.L, ev.regularisation)
    r = data.full.y - data.full.matrix(bs) @ c
    np.testing.assert_allclose(ev.objectives[0], np.mean(r**2), rtol=1e-7)


def test_degenerate_chromosome_gets_the_worst_objectives(split_data):
    genes = np.full(split_data.n_genes, 7)
    genes[: K - 1] = 0
    ev = evaluate_generalising(genes, split_data)
    assert ev.degenerate and "all-zero" in ev.reason
    np.testing.assert_array_equal(ev.objectives, WORST_OBJECTIVES)


def test_problem_in_generalising_mode(flight):
    t, q, dq, ddq, tau = flight
    prob = QuadrotorProblem(
        t, q, dq, ddq, tau, memberships=K, holdout=HoldoutSplit(), regulariser="smooth", max_nfev=2
    )
    assert prob.split_data.folds is not None  # cross-validation by default
    assert prob.objective_names == HOLDOUT_OBJECTIVE_NAMES
    genes = np.random.default_rng(5).integers(1, 65536, (3, prob.layout.n_genes))
    res = prob.evaluate(genes)
    clone = pickle.loads(pickle.dumps(prob))
    assert clone._split is None  # arrays and options only
    np.testing.assert_array_equal(clone.evaluate(genes).objectives, res.objectives)
    paper = QuadrotorProblem(t, q, dq, ddq, tau, memberships=K)
    assert paper.objective_names == ("mse", "max_abs_error", "log10_cond")
    with pytest.raises(ValueError, match="holdout must be a HoldoutSplit or None; got 'blocks'"):
        QuadrotorProblem(t, q, dq, ddq, tau, memberships=K, holdout="blocks")
