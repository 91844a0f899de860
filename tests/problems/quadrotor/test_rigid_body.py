"""The rigid-body white-box against the ground truth and brute force."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.cases import get_case
from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics
from problems.quadrotor.rigid_body import (
    RigidBodyModel,
    entries_of_tensor,
    fit_rigid_body,
    fit_rigid_body_arrays,
    physically_valid,
    tensor_from_entries,
    tensor_torque_basis,
)

PRODUCTS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, Ixy=0.02, Ixz=-0.04, Iyz=0.035)


def states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform([-0.8, -0.8, -3.0], [0.8, 0.8, 3.0], size=(n, 3))
    return q, rng.normal(0, 2, size=(n, 3)), rng.normal(0, 5, size=(n, 3))


def test_basis_torques_are_the_ground_truths():
    """tau = basis @ entries(I) equals the model's inverse dynamics (itself checked against
    the Lagrangian by complex step in test_model.py)."""
    q, dq, ddq = states(100, 0)
    basis = tensor_torque_basis(q, dq, ddq)
    assert basis.shape == (100, 3, 6)
    tau = basis @ entries_of_tensor(PRODUCTS.inertia)
    assert_allclose(tau, inverse_dynamics(q, dq, ddq, PRODUCTS), atol=1e-12)


def test_fit_recovers_the_tensor_of_noise_free_rigid_data():
    q, dq, ddq = states(200, 1)
    fit = fit_rigid_body_arrays(q, dq, ddq, inverse_dynamics(q, dq, ddq, PRODUCTS))
    assert fit.unconstrained_valid and fit.cost_increase == 0.0
    assert_allclose(fit.model.tensor, PRODUCTS.inertia, atol=1e-12)
    assert_allclose(
        fit.model.torque(q, dq, ddq), inverse_dynamics(q, dq, ddq, PRODUCTS), atol=1e-11
    )


def test_a_case_with_noise_is_fitted_within_the_noise():
    train, test = get_case("products-sines-noisy").datasets()
    fit = fit_rigid_body(train)
    assert np.abs(fit.model.tensor - PRODUCTS.inertia).max() < 2e-3
    from problems.quadrotor.assessment import torque_errors

    assert torque_errors(fit.model, test).relative_rms < 1e-3


def test_physical_validity():
    assert physically_valid(np.diag([0.5, 0.7, 0.9]))
    assert physically_valid(np.diag([1.0, 1.0, 2.0]))  # a flat disc: the triangle's edge
    assert not physically_valid(np.diag([0.1, 0.1, 0.5]))  # positive definite, no body
    assert not physically_valid(np.diag([-0.1, 0.7, 0.9]))
    assert not physically_valid(tensor_from_entries(np.array([1, 2, 0, 1, 0, 1.0])))


def test_the_constrained_fit_is_valid_and_no_valid_tensor_fits_better():
    """Torques of an impossible tensor: the unconstrained fit returns it, the physical fit a
    valid one whose residual no random valid tensor near it beats (brute force)."""
    impossible = np.diag([0.1, 0.15, 0.5]) + tensor_from_entries(np.array([0, 0.01, 0, 0, 0, 0.0]))
    q, dq, ddq = states(150, 2)
    basis = tensor_torque_basis(q, dq, ddq)
    tau = basis @ entries_of_tensor(impossible)
    free = fit_rigid_body_arrays(q, dq, ddq, tau, physical=False)
    assert not free.unconstrained_valid and not free.physical
    assert_allclose(free.model.tensor, impossible, atol=1e-12)
    fit = fit_rigid_body_arrays(q, dq, ddq, tau)
    assert physically_valid(fit.model.tensor, rtol=1e-9) and fit.cost_increase > 0

    def residual(t):
        return np.linalg.norm(basis @ entries_of_tensor(t) - tau)

    best = residual(fit.model.tensor)
    rng = np.random.default_rng(3)
    tried = 0
    for _ in range(4000):
        t = fit.model.tensor + tensor_from_entries(rng.normal(0, 0.01, 6))
        if physically_valid(t):
            tried += 1
            assert residual(t) >= best * (1 - 1e-9)
    assert tried > 100


def test_model_document_round_trips(tmp_path):
    model = RigidBodyModel(PRODUCTS.inertia, {"data": "x"})
    path = model.save(tmp_path / "model.json")
    import json

    again = RigidBodyModel.from_dict(json.loads(path.read_text()))
    assert_allclose(again.tensor, PRODUCTS.inertia, atol=0)
    assert again.provenance == {"data": "x"}
    with pytest.raises(ValueError, match="not a fuzzygenetic.RigidBodyModel/1 document"):
        RigidBodyModel.from_dict({"format": "other"})
