"""Products of inertia, entry structures, models of every family on disk, and the class search."""

import json

import numpy as np
import pandas as pd
import pytest
from quadrotor_motions import sum_of_sines_motion

from problems.quadrotor.class_search import score_class, search_model_class
from problems.quadrotor.final_model import fit_model
from problems.quadrotor.fuzzy.entry_structure import FULL_ENTRIES, entries_spec, parse_entries
from problems.quadrotor.fuzzy.families import parse_family
from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel, ModelError, load_model
from problems.quadrotor.fuzzy.genes import uniform_genes
from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES
from problems.quadrotor.physics.model import (
    QuadrotorParams,
    euler_rate_matrix,
    inertia_matrix,
    inertia_matrix_gradient,
    kinetic_energy,
)
from problems.quadrotor.solve.training import TrainingData

PRODUCTS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, Ixy=0.02, Ixz=-0.04, Iyz=0.035)


def test_products_of_inertia_give_the_full_tensor_formulas():
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.6, 0.6, (30, 3))
    J = inertia_matrix(q, PRODUCTS)
    phi, theta = q[:, 0], q[:, 1]
    # the project note, section 8: J11 = I11, J12 = I12 cos(phi) - I13 sin(phi)
    np.testing.assert_allclose(J[:, 0, 0], 0.5, atol=1e-15)
    np.testing.assert_allclose(J[:, 0, 1], 0.02 * np.cos(phi) - (-0.04) * np.sin(phi), atol=1e-15)
    w3 = np.stack([-np.sin(theta), np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)], 1)
    np.testing.assert_allclose(J[:, 0, 2], w3 @ PRODUCTS.inertia[0], atol=1e-15)
    W = euler_rate_matrix(q)
    np.testing.assert_allclose(J, np.einsum("nri,rs,nsj->nij", W, PRODUCTS.inertia, W), atol=1e-15)
    h = 1e-6
    for k in range(3):
        e = h * np.eye(3)[k]
        fd = (inertia_matrix(q + e, PRODUCTS) - inertia_matrix(q - e, PRODUCTS)) / (2 * h)
        np.testing.assert_allclose(inertia_matrix_gradient(q, PRODUCTS)[..., k], fd, atol=1e-8)
    assert np.all(kinetic_energy(q, rng.normal(size=(30, 3)), PRODUCTS) > 0)


def test_products_of_inertia_are_validated():
    assert not QuadrotorParams().has_products and PRODUCTS.has_products
    with pytest.raises(ValueError, match="Ixy must be a finite number"):
        QuadrotorParams(Ixy=float("nan"))
    with pytest.raises(ValueError, match="not positive definite"):
        QuadrotorParams(Ix=0.1, Iy=0.1, Ixy=0.2)


def test_entry_structures_parse_and_print():
    assert parse_entries("paper") == PAPER_ENTRIES and parse_entries("full") == FULL_ENTRIES
    text = "D11=,D12=phi,D13=phi+theta,D22=phi,D23=theta+phi,D33=theta"
    entries = parse_entries(text)
    assert [e.inputs for e in entries] == [(), (0,), (0, 1), (0,), (0, 1), (1,)]
    assert parse_entries(entries_spec(entries)) == entries
    assert entries_spec(PAPER_ENTRIES) == "paper"
    with pytest.raises(ValueError, match="D does not depend on psi"):
        parse_entries("D11=psi,D12=,D13=,D22=,D23=,D33=")
    with pytest.raises(ValueError, match="missing D33"):
        parse_entries("D11=,D12=,D13=,D22=,D23=")
    with pytest.raises(ValueError, match="NAME=INPUTS"):
        parse_entries("D11")


@pytest.mark.parametrize("family,order", [("bspline4", 1), ("bspline3", 0), ("bspline2", 1)])
def test_models_of_every_family_round_trip_through_json(family, order, tmp_path):
    q, dq, ddq, tau = sum_of_sines_motion(n=200, params=PRODUCTS)
    data = TrainingData(q, dq, ddq, tau, 3, FULL_ENTRIES, family=family, consequent_order=order)
    model = fit_model(uniform_genes(data.n_partitions, 3), data, refine=False)
    assert model.family == parse_family(family) and model.consequent_order == order
    # the model's own inverse dynamics equals the regression's prediction A c
    pred = model.torque(q, dq, ddq)
    bs = [np.array([0.5])] * data.n_partitions
    np.testing.assert_allclose(
        pred.T.ravel(), data.regression.matrix(bs) @ model.consequents, atol=1e-10
    )
    saved = json.loads(model.save(tmp_path / "m.json").read_text())
    assert saved["structure"]["family"] == family
    assert saved["structure"]["consequent_order"] == order
    np.testing.assert_array_equal(load_model(tmp_path / "m.json").torque(q, dq, ddq), pred)
    saved["structure"]["family"] = "spline"
    with pytest.raises(ModelError, match="structure.family: family must be one of"):
        FuzzyInertiaModel.from_dict(saved)


def test_older_model_files_are_the_papers_model_class(excited, sum_of_sines):
    q, dq, ddq, _ = sum_of_sines()
    model = fit_model(uniform_genes(), excited, refine=False)
    old = model.to_dict()
    del old["structure"]["family"], old["structure"]["consequent_order"]  # before issue 24
    loaded = FuzzyInertiaModel.from_dict(old)
    assert loaded.family.spec == "zadeh" and loaded.consequent_order == 1
    np.testing.assert_array_equal(loaded.torque(q, dq, ddq), model.torque(q, dq, ddq))


def _flight(params, n=300, noise=0.0, seed=3):
    q, dq, ddq, tau = sum_of_sines_motion(n=n, seed=seed, params=params)
    tau = tau + noise * np.sqrt(np.mean(tau**2)) * np.random.default_rng(seed).normal(
        size=tau.shape
    )
    t = np.linspace(0, 6, n)
    cols = {"t": t}
    for name, arr in (("", q), ("d", dq), ("dd", ddq)):
        for k, c in enumerate(("phi", "theta", "psi")):
            cols[f"{name}{c}"] = arr[:, k]
    for k, c in enumerate(("phi", "theta", "psi")):
        cols[f"tau_{c}"] = tau[:, k]
    return pd.DataFrame(cols)


def test_the_class_search_keeps_the_lowest_cross_validation_error():
    train = _flight(PRODUCTS, noise=0.01)
    choice = search_model_class(train, knot_counts=(2, 3))
    first = choice.trials[:2]
    assert [s.model_class.knots for s in first] == [2, 3]
    assert choice.best.cv_mse <= min(s.cv_mse for s in first)
    # every accepted change lowered the error: the chosen class's score is the lowest of all
    # the classes the elimination compared it with, and re-scoring it gives the same number
    assert choice.best.cv_mse == min(s.cv_mse for s in choice.trials)
    again = score_class(train, choice.best.model_class)
    assert again.cv_mse == choice.best.cv_mse
    assert choice.model.provenance["model_class"] == choice.best.model_class.to_dict()
    assert choice.model.entries == choice.best.model_class.entries


def test_the_class_search_finds_the_truths_constant_entry():
    # principal axes: D11 = Ix is constant and D12 = 0; a model that lets them vary only
    # fits noise, and the elimination removes inputs of D11 and D12
    train = _flight(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9), noise=0.02)
    choice = search_model_class(train, knot_counts=(2,))
    inputs = {e.name: e.inputs for e in choice.best.model_class.entries}
    assert len(inputs["D11"]) + len(inputs["D12"]) < 4
    assert 1 in inputs["D13"]  # J13 = -Ix sin(theta): its input stays


def test_a_repeated_class_search_is_run_once_per_data_and_options():
    train = _flight(PRODUCTS, noise=0.01)
    first = search_model_class(train, knot_counts=(2,), prune=False)
    # the same data in another table, the same options: the search already run
    assert search_model_class(train.copy(), knot_counts=(2,), prune=False) is first
    # other data, or other options: a search of their own
    other = train.copy()
    other.loc[0, "tau_phi"] += 1e-3
    assert search_model_class(other, knot_counts=(2,), prune=False) is not first
    assert search_model_class(train, knot_counts=(3,), prune=False) is not first
