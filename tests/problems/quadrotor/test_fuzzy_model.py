"""The identified model: torques, inertia matrix, JSON round trip, errors."""

import json

import numpy as np
import pytest

from problems.quadrotor.final_model import fit_model
from problems.quadrotor.fuzzy.fuzzy_model import FuzzyInertiaModel, load_model
from problems.quadrotor.fuzzy.genes import uniform_genes
from problems.quadrotor.fuzzy.regression import stack_torques
from problems.quadrotor.physics.model import inertia_matrix
from problems.quadrotor.scoring.evaluation import evaluate_chromosome


def test_fitted_model_torques_inertia_and_json_round_trip(excited, sum_of_sines, unequal, tmp_path):
    q, dq, ddq, tau = sum_of_sines()
    model = fit_model(uniform_genes(), excited, max_nfev=4, provenance={"seed": 7})
    ev = evaluate_chromosome(uniform_genes(), excited, max_nfev=4)
    # the model's own inverse dynamics (analytic TSK gradients, Christoffel formula) equals the
    # regression's prediction A c
    pred = model.torque(q, dq, ddq)
    np.testing.assert_allclose(stack_torques(tau - pred), _residual(excited, ev), atol=1e-9)
    assert np.sqrt(np.mean((pred - tau) ** 2)) < 1e-2 * np.abs(tau).max()
    D = model.inertia_matrix(q)
    np.testing.assert_array_equal(D, D.transpose(0, 2, 1))
    # each entry against the truth (identified up to the data's excitation: a loose check)
    truth = inertia_matrix(q, unequal)
    assert abs(model.entry("D11", q)[0] - truth[0, 0, 0]) < 0.05
    np.testing.assert_allclose(model.entry("D13", q), truth[:, 0, 2], atol=0.05)
    values = model.entry_values(q)
    assert list(values) == ["D11", "D12", "D13", "D22", "D23", "D33"]
    for name, (r, s) in [("D13", (0, 2)), ("D23", (1, 2)), ("D33", (2, 2))]:
        np.testing.assert_array_equal(values[name], D[:, r, s])
    path = model.save(tmp_path / "model.json")
    loaded = load_model(path)
    np.testing.assert_array_equal(loaded.torque(q, dq, ddq), pred)
    assert loaded.provenance["seed"] == 7
    assert loaded.provenance["data_source"] == "test:excited"
    assert loaded.provenance["objectives"]["mse"] == pytest.approx(ev.objectives[0])
    assert json.loads(path.read_text())["structure"]["memberships"] == 5


def _residual(data, ev):
    return data.y - data.regression.matrix(ev.breakpoints) @ ev.c


def test_model_errors(tmp_path, excited):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="format"):
        load_model(bad)
    model = fit_model(uniform_genes(), excited, refine=False)
    d = model.to_dict()
    del d["consequents"]
    with pytest.raises(ValueError, match="consequents"):
        FuzzyInertiaModel.from_dict(d)
    with pytest.raises(ValueError, match="unknown entry"):
        model.entry("D99", np.zeros((1, 3)))
    genes = uniform_genes()
    genes[:4] = 0
    with pytest.raises(ValueError, match="degenerate"):
        fit_model(genes, excited)


def test_steep_transitions_name_the_narrow_intervals_and_the_samples_inside():
    from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES

    ranges = np.array([[-0.5, 0.5], [-0.4, 0.6], [-1.0, 1.0]])
    uniform = np.array([0.25, 0.5, 0.75])
    # partitions in order D13(theta), D22(phi), D23(phi), D23(theta), D33(phi), D33(theta)
    bs = [uniform.copy() for _ in range(6)]
    bs[2] = np.array([0.3, 0.305, 0.8])  # D23(phi): an interval of 0.5 % of the range
    bs[5] = np.array([0.2, 0.6, 0.6])  # D33(theta): a step (zero width)
    model = FuzzyInertiaModel(PAPER_ENTRIES, 5, ranges, bs, np.zeros(172), {})
    q = np.zeros((4, 3))
    q[:, 0] = [-0.198, -0.197, -0.1, 0.3]  # phi = -0.5 + 0.3025: two inside D23(phi)'s interval
    q[:, 1] = [0.21, 0.19, 0.1, 0.0]  # beside D33(theta)'s step at theta = 0.2, none on it
    steep = model.steep_transitions(q=q)
    assert [r["partition"] for r in steep] == ["D23(phi)", "D33(theta)"]
    assert steep[0]["lo"] == pytest.approx(-0.2) and steep[0]["hi"] == pytest.approx(-0.195)
    assert steep[0]["width"] == pytest.approx(0.005) and steep[0]["samples"] == 2
    assert steep[1]["width"] == 0.0 and steep[1]["lo"] == steep[1]["hi"] == pytest.approx(0.2)
    assert steep[1]["samples"] == 0
    assert [r["partition"] for r in model.steep_transitions(min_width=0.004)] == ["D33(theta)"]
    assert "samples" not in model.steep_transitions()[0]
