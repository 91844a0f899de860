"""The grey-box (rigid body + fuzzy correction) against brute force and the truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor import greybox
from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.cases import SINES, IdentificationCase
from problems.quadrotor.greybox import CorrectionClass, GreyBoxModel, GreyBoxScore, fit_greybox
from problems.quadrotor.physics.data import dataset_arrays
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.rigid_body import fit_rigid_body
from problems.quadrotor.scoring.holdout import HoldoutSplit

RIGID = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, Ixy=0.02, Ixz=-0.04, Iyz=0.035)
GIMBAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, gimbal_Iz=0.12)
ONE = (CorrectionClass(2, 0),)


def case_data(params: QuadrotorParams, noise: float = 0.0):
    case = IdentificationCase(
        name="t", description="", params=params, flight=SINES, dt=0.04,
        train_window=(0.0, 16.0), test_window=(17.0, 27.0), noise=noise, seed=3,
    )  # fmt: skip
    return case.datasets()


@pytest.fixture(scope="module")
def gimbal():
    return case_data(GIMBAL, noise=0.01)


def test_a_noise_free_rigid_body_is_recovered_exactly():
    train, test = case_data(RIGID)
    fit = fit_greybox(train, corrections=ONE)
    assert_allclose(fit.model.tensor, RIGID.inertia, atol=1e-9)
    assert torque_errors(fit.model, test).relative_rms < 1e-8
    # every held-out error is rounding: a tie, which the rigid body alone wins
    assert fit.best.correction is None and fit.correction_share == 0.0
    assert "needs no fuzzy correction" in fit.verdict()
    assert_allclose(fit.model.tensor, fit_rigid_body(train, physical=False).model.tensor, atol=0)


def test_a_gimbal_needs_the_correction_and_gets_it(gimbal):
    train, test = gimbal
    fit = fit_greybox(train, corrections=ONE)
    rigid = fit_rigid_body(train).model
    assert fit.best.correction == ONE[0] and math.isfinite(fit.best.regularisation)
    assert fit.rigid_over_best > 5 and fit.correction_share > 0.01
    assert "worth it" in fit.verdict()
    assert (
        torque_errors(fit.model, test).relative_rms < 0.2 * torque_errors(rigid, test).relative_rms
    )
    s = fit.summary()
    assert s["chosen"]["correction"]["knots"] == 2 and len(s["trials"]) == 1 + len(
        greybox.GREYBOX_LAMBDAS
    )
    json.dumps(s)


def test_cross_validation_equals_brute_force_fold_fits(gimbal):
    """Each fold's fit by lstsq of the augmented system [A; sqrt(m s lambda) D] on the fold's
    m fit rows (s: the correction columns' mean squared entry over all rows), the held-out
    block predicted: the same mean squared error."""
    train, _ = gimbal
    t, q, dq, ddq, tau = dataset_arrays(train)
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    data, bs = greybox._correction_data(q, dq, ddq, tau, ONE[0], ranges)
    A = np.hstack([greybox.rigid_matrix(q, dq, ddq), data.matrix(bs)])
    y = tau.T.reshape(-1)
    n = len(t)
    folds = HoldoutSplit().fold_indices(t)
    lambdas = (1e-5, 1e-2)
    got = greybox._cv_scores(A, y, folds, n, lambdas)
    s = np.mean(A[:, 6:] ** 2)
    for lam, value in zip(lambdas, got, strict=True):
        total = 0.0
        for held, excluded in folds:
            fit_rows = np.setdiff1d(np.arange(3 * n), greybox._rows(excluded, n))
            Af = A[fit_rows]
            D = np.hstack([np.zeros((A.shape[1] - 6, 6)), np.eye(A.shape[1] - 6)])
            aug = np.vstack([Af, math.sqrt(len(fit_rows) * s * lam) * D])
            rhs = np.concatenate([y[fit_rows], np.zeros(D.shape[0])])
            x = np.linalg.lstsq(aug, rhs, rcond=None)[0]
            rows = greybox._rows(held, n)
            total += np.sum((A[rows] @ x - y[rows]) ** 2)
        assert value == pytest.approx(total / (3 * n), rel=1e-7)


def test_the_chunked_refit_equals_one_fit(gimbal, monkeypatch):
    train, _ = gimbal
    fit = fit_greybox(train, corrections=ONE, lambdas=(1e-3,))
    monkeypatch.setattr(greybox, "CHUNK_SAMPLES", 37)
    _, q, dq, ddq, tau = dataset_arrays(train)
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    chunked = greybox.refit_candidate(q, dq, ddq, tau, fit.best, ranges, None)
    assert_allclose(chunked.tensor, fit.model.tensor, rtol=1e-9, atol=1e-12)
    assert_allclose(
        chunked.correction.consequents, fit.model.correction.consequents, rtol=1e-7, atol=1e-10
    )


def test_a_single_split_scores_its_selection_part(gimbal):
    train, _ = gimbal
    split = HoldoutSplit("final", fraction=0.25)
    fit = fit_greybox(train, corrections=ONE, lambdas=(1e-3,), holdout=split)
    t, q, dq, ddq, tau = dataset_arrays(train)
    fit_idx, held = split.indices(t)
    rigid = fit_rigid_body(train.iloc[fit_idx], physical=False).model
    error = rigid.torque(q[held], dq[held], ddq[held]) - tau[held]
    assert fit.rigid.cv_mse == pytest.approx(np.mean(error**2), rel=1e-9)


def test_model_gradient_round_trip_and_no_correction(gimbal, tmp_path):
    train, _ = gimbal
    model = fit_greybox(train, corrections=ONE).model
    q = dataset_arrays(train)[1][:20]
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (model.inertia_matrix(q + e) - model.inertia_matrix(q - e)) / (2 * h)
        assert_allclose(model.inertia_matrix_gradient(q)[..., k], fd, atol=1e-7)
    again = GreyBoxModel.from_dict(json.loads(model.save(tmp_path / "m.json").read_text()))
    assert_allclose(again.inertia_matrix(q), model.inertia_matrix(q), atol=1e-15)
    bare = GreyBoxModel(RIGID.inertia, None)
    assert bare.n_linear == 6 and not bare.correction_torque(q, q, q).any()
    assert GreyBoxScore(None, math.inf, 1.0).to_dict()["regularisation"] is None


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"lambdas": (0.0,)}, "lambdas must be positive finite"),
        ({"lambdas": ()}, "lambdas must be positive finite"),
        ({"corrections": ()}, "corrections must be CorrectionClass"),
        ({"holdout": "folds"}, "holdout must be a HoldoutSplit"),
        ({"holdout": HoldoutSplit("final", fraction=0.01, guard=100.0)}, "leaves an empty fit"),
    ],
)
def test_bad_options_are_named(gimbal, kw, message):
    with pytest.raises(ValueError, match=message):
        fit_greybox(gimbal[0], **kw)


def test_a_correction_class_the_samples_do_not_support_is_no_candidate(gimbal):
    """Issue 29 item 4 on the default path: roll never visits the lower half of its range but
    for one sample, so a 3-knot correction's lower interval holds less than 1 % of the samples
    (counted by hand here); that class is not scored, the 2-knot ones are."""
    train = gimbal[0].copy()
    phi = np.abs(train["phi"].to_numpy())
    phi[0] = -phi.max()  # the range's lower half holds this one sample
    train["phi"] = phi
    lo, hi = phi.min(), phi.max()
    assert np.sum(phi < lo + 0.5 * (hi - lo)) < 0.01 * len(phi)
    classes = (CorrectionClass(2, 0), CorrectionClass(3, 1))
    fit = fit_greybox(train, corrections=classes, evaluation_samples=None)
    scored = {s.correction for s in fit.trials if s.correction is not None}
    assert scored == {CorrectionClass(2, 0)}
    assert fit.best.correction in (None, CorrectionClass(2, 0))
