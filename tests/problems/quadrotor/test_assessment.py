"""Assessment of identified models against independent truth: torque and inertia-matrix errors."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from problems.quadrotor.assessment import (
    ENTRY_INDICES,
    InertiaGrid,
    inertia_errors,
    inertia_grid,
    relative_rms_torque_error,
    steep_transition_warning,
    steep_transitions,
    torque_errors,
)
from problems.quadrotor.final_model import fit_model
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.physics.data import COLUMNS, simulate_dataset
from problems.quadrotor.physics.model import QuadrotorParams, inverse_dynamics
from problems.quadrotor.solve import TrainingData

UNEQUAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def closed_form_inertia(q: np.ndarray, p: QuadrotorParams) -> np.ndarray:
    """J(q) = W^T I W written out entry by entry (the note's formulas), ``(N, 3, 3)``."""
    sp, cp = np.sin(q[:, 0]), np.cos(q[:, 0])
    st, ct = np.sin(q[:, 1]), np.cos(q[:, 1])
    J = np.zeros((q.shape[0], 3, 3))
    J[:, 0, 0] = p.Ix
    J[:, 0, 2] = J[:, 2, 0] = -p.Ix * st
    J[:, 1, 1] = p.Iy * cp**2 + p.Iz * sp**2
    J[:, 1, 2] = J[:, 2, 1] = (p.Iy - p.Iz) * cp * sp * ct
    J[:, 2, 2] = p.Ix * st**2 + p.Iy * sp**2 * ct**2 + p.Iz * cp**2 * ct**2
    return J


def dataset(q: np.ndarray) -> pd.DataFrame:
    """A data set at attitudes ``q`` ``(N, 3)`` (rates, accelerations and torques zero)."""
    n = q.shape[0]
    values = np.zeros((n, len(COLUMNS)))
    values[:, 0] = np.arange(n, dtype=float)
    values[:, 1:4] = q
    return pd.DataFrame(values, columns=list(COLUMNS))


class TruthPlus:
    """A model whose D(q) is the closed-form truth plus a perturbation ``delta(q)``."""

    def __init__(self, params, delta):
        self.params, self.delta = params, delta

    def inertia_matrix(self, q):
        return closed_form_inertia(q, self.params) + self.delta(q)


class ConstantMatrix:
    def __init__(self, D):
        self.D = D

    def inertia_matrix(self, q):
        return np.broadcast_to(self.D, (q.shape[0], 3, 3)).copy()


class ScaledTruthTorque:
    def __init__(self, params, factor):
        self.params, self.factor = params, factor

    def torque(self, q, dq, ddq):
        return self.factor * inverse_dynamics(q, dq, ddq, self.params)


@pytest.fixture(scope="module")
def sines():
    return simulate_dataset("excitation", dt=0.05, duration=12.0, params=UNEQUAL)


# ---- torque errors ----------------------------------------------------------------------------


def test_exact_torque_model_has_zero_error(sines):
    errors = torque_errors(ScaledTruthTorque(UNEQUAL, 1.0), sines)
    assert errors.relative_rms == 0.0 and errors.mse == 0.0 and errors.max_abs == 0.0
    assert errors.n_samples == len(sines)


def test_scaled_torque_model_has_the_scale_as_relative_error(sines):
    tau = sines[["tau_phi", "tau_theta", "tau_psi"]].to_numpy()
    errors = torque_errors(ScaledTruthTorque(UNEQUAL, 1.01), sines)
    assert errors.relative_rms == pytest.approx(0.01, rel=1e-10)
    assert relative_rms_torque_error(ScaledTruthTorque(UNEQUAL, 0.97), sines) == pytest.approx(
        0.03, rel=1e-10
    )
    assert errors.mse == pytest.approx(1e-4 * np.mean(tau**2), rel=1e-10)
    assert errors.max_abs == pytest.approx(0.01 * np.abs(tau).max(), rel=1e-10)
    assert json.loads(json.dumps(errors.to_dict()))["relative_rms"] == errors.relative_rms


def test_torque_errors_reject_bad_models_and_zero_torques(sines):
    class WrongShape:
        def torque(self, q, dq, ddq):
            return np.zeros((q.shape[0], 2))

    with pytest.raises(ValueError, match=r"model.torque must return shape \(241, 3\)"):
        torque_errors(WrongShape(), sines)
    with pytest.raises(ValueError, match="torques are all zero"):
        torque_errors(ScaledTruthTorque(UNEQUAL, 1.0), dataset(np.zeros((5, 3))))


# ---- the grid -------------------------------------------------------------------------------


def test_support_keeps_a_band_around_a_curve_and_drops_far_points():
    # dense samples on the diagonal theta = phi: in normalised coordinates the distance of grid
    # point (i, j) to the line is |i - j| h / sqrt(2), so exactly the points with |i - j| <= 1
    # are within one grid step h
    s = np.linspace(-0.4, 0.4, 4001)
    q = np.column_stack([s, s, np.linspace(0.0, 2.0, s.size)])
    grid = inertia_grid(dataset(q), n=11, radius=1.0)
    i, j = np.meshgrid(np.arange(11), np.arange(11), indexing="ij")
    np.testing.assert_array_equal(grid.on_support, np.abs(i - j) <= 1)
    assert grid.n_points == 11 + 2 * 10
    np.testing.assert_allclose(grid.phi, np.linspace(-0.4, 0.4, 11))
    np.testing.assert_allclose(grid.q[:, 2], 1.0)  # psi at the middle of the data's range
    assert np.all(np.abs(grid.q[:, 0] - grid.q[:, 1]) <= 0.08 + 1e-12)
    # two grid steps keep |i - j| <= 2 (distance sqrt(2) h <= 2 h < 3 h / sqrt(2))
    wider = inertia_grid(dataset(q), n=11, radius=2.0)
    np.testing.assert_array_equal(wider.on_support, np.abs(i - j) <= 2)


def test_a_sum_of_sines_fills_most_of_its_box_and_a_flat_trajectory_does_not(sines):
    filled = inertia_grid(sines, n=21).on_support.mean()
    curve = inertia_grid(simulate_dataset("paper", dt=0.01), n=21).on_support.mean()
    assert filled > 0.5 > 0.25 > curve


def test_grid_rejects_bad_arguments(sines):
    with pytest.raises(ValueError, match="n must be an integer >= 2"):
        inertia_grid(sines, n=1)
    with pytest.raises(ValueError, match="radius must be a positive number"):
        inertia_grid(sines, radius=0.0)


# ---- inertia errors -------------------------------------------------------------------------


def test_known_constant_perturbations_give_known_max_errors(sines):
    delta = {"D11": 0.01, "D12": 0.02, "D13": -0.03, "D22": 0.0, "D23": 0.005, "D33": -0.04}
    P = np.zeros((3, 3))
    for name, (r, s) in ENTRY_INDICES.items():
        P[r, s] = P[s, r] = delta[name]
    grid = inertia_grid(sines, n=21)
    errors = inertia_errors(TruthPlus(UNEQUAL, lambda q: P), UNEQUAL, grid)
    J = closed_form_inertia(grid.q, UNEQUAL)
    scale = np.abs(J).max()
    assert errors.scale == pytest.approx(scale, rel=1e-12)
    for name in ENTRY_INDICES:
        assert errors.max_abs[name] == pytest.approx(abs(delta[name]), abs=1e-12)
        assert errors.scaled[name] == pytest.approx(abs(delta[name]) / scale, abs=1e-12)
    assert errors.relative["D12"] is None  # identically zero in the truth
    assert errors.relative["D23"] == pytest.approx(0.005 / np.abs(J[:, 1, 2]).max(), rel=1e-9)
    assert errors.relative["D11"] == pytest.approx(0.01 / UNEQUAL.Ix, rel=1e-9)
    assert errors.worst_entry == "D33" and errors.worst_scaled == errors.scaled["D33"]
    assert errors.n_points == grid.n_points


def test_a_varying_perturbation_is_measured_at_its_worst_grid_point(sines):
    grid = inertia_grid(sines, n=21)

    def delta(q):
        P = np.zeros((q.shape[0], 3, 3))
        P[:, 1, 1] = 0.1 * np.sin(q[:, 0])
        return P

    errors = inertia_errors(TruthPlus(UNEQUAL, delta), UNEQUAL, grid)
    assert errors.max_abs["D22"] == pytest.approx(0.1 * np.abs(np.sin(grid.q[:, 0])).max())
    assert errors.max_abs["D13"] == pytest.approx(0.0, abs=1e-12)
    assert errors.worst_entry == "D22"


def test_equal_inertias_have_no_relative_error_for_the_zero_entries():
    paper = QuadrotorParams()
    grid = inertia_grid(simulate_dataset("paper", dt=0.05), n=11)
    errors = inertia_errors(TruthPlus(paper, lambda q: 0.0), paper, grid)
    assert errors.relative["D12"] is None and errors.relative["D23"] is None
    assert errors.relative["D13"] == pytest.approx(0.0, abs=1e-12)
    assert errors.worst_scaled == pytest.approx(0.0, abs=1e-12)


def test_eigenvalues_at_level_attitude_are_the_principal_moments():
    grid = inertia_grid(dataset(np.zeros((5, 3))))
    assert grid.n_points == 1  # zero range: a single grid value per coordinate
    errors = inertia_errors(TruthPlus(UNEQUAL, lambda q: 0.0), UNEQUAL, grid)
    assert errors.truth_min_eigenvalue == pytest.approx(0.5, rel=1e-12)
    assert errors.min_eigenvalue == pytest.approx(0.5, rel=1e-12)
    assert errors.positive_definite


def test_eigenvalues_at_a_pitched_attitude_match_the_closed_form():
    # phi = 0: J = [[Ix, 0, -Ix s], [0, Iy, 0], [-Ix s, 0, Ix s^2 + Iz c^2]]; its eigenvalues
    # are Iy and those of the 2 x 2 block with trace T and determinant Ix Iz c^2
    theta = 0.6
    s, c = np.sin(theta), np.cos(theta)
    p = UNEQUAL
    trace = p.Ix + p.Ix * s**2 + p.Iz * c**2
    det = p.Ix * p.Iz * c**2
    expected = min(p.Iy, (trace - np.sqrt(trace**2 - 4 * det)) / 2)
    grid = inertia_grid(dataset(np.tile([0.0, theta, 0.3], (5, 1))))
    errors = inertia_errors(TruthPlus(p, lambda q: 0.0), p, grid)
    assert errors.truth_min_eigenvalue == pytest.approx(expected, rel=1e-12)
    assert errors.min_eigenvalue == pytest.approx(expected, rel=1e-12)


def test_a_rotated_matrix_with_a_negative_eigenvalue_is_flagged(sines):
    R = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()
    grid = inertia_grid(sines, n=11)
    pd_model = ConstantMatrix(R @ np.diag([0.2, 0.5, 0.9]) @ R.T)
    not_pd = ConstantMatrix(R @ np.diag([-0.05, 0.5, 0.9]) @ R.T)
    good = inertia_errors(pd_model, UNEQUAL, grid)
    bad = inertia_errors(not_pd, UNEQUAL, grid)
    assert good.min_eigenvalue == pytest.approx(0.2, rel=1e-10) and good.positive_definite
    assert bad.min_eigenvalue == pytest.approx(-0.05, rel=1e-10) and not bad.positive_definite
    summary = json.loads(json.dumps(bad.to_dict()))
    assert summary["positive_definite"] is False
    assert summary["relative"]["D12"] is None
    assert summary["min_eigenvalue"] == pytest.approx(-0.05, rel=1e-10)


def test_identified_model_errors_match_its_entries(sines):
    model = fit_model(uniform_genes(), TrainingData.from_dataset(sines), refine=False)
    grid = inertia_grid(sines, n=15)
    errors = inertia_errors(model, UNEQUAL, grid)
    values = model.entry_values(grid.q)
    J = closed_form_inertia(grid.q, UNEQUAL)
    for name in ("D13", "D22", "D23", "D33"):
        r, s = ENTRY_INDICES[name]
        assert errors.max_abs[name] == pytest.approx(np.abs(values[name] - J[:, r, s]).max())


def test_inertia_errors_reject_bad_input(sines):
    grid = inertia_grid(sines, n=5)

    class WrongShape:
        def inertia_matrix(self, q):
            return np.zeros((q.shape[0], 2, 2))

    with pytest.raises(ValueError, match=r"must return shape \(\d+, 3, 3\)"):
        inertia_errors(WrongShape(), UNEQUAL, grid)
    with pytest.raises(ValueError, match="non-finite"):
        inertia_errors(ConstantMatrix(np.full((3, 3), np.nan)), UNEQUAL, grid)
    with pytest.raises(ValueError, match="params must be a QuadrotorParams"):
        inertia_errors(ConstantMatrix(np.eye(3)), {"Ix": 1.0}, grid)
    empty = InertiaGrid(grid.phi, grid.theta, grid.on_support & False, np.zeros((0, 3)), 1.0)
    with pytest.raises(ValueError, match="no points"):
        inertia_errors(ConstantMatrix(np.eye(3)), UNEQUAL, empty)


def _steep_model():
    from problems.quadrotor.fuzzy import FuzzyInertiaModel
    from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES

    ranges = np.array([[-0.5, 0.5], [-0.5, 0.5], [-1.0, 1.0]])
    bs = [np.array([0.25, 0.5, 0.75]) for _ in range(6)]
    bs[2] = np.array([0.3, 0.305, 0.8])  # D23(phi): 0.5 % of the range
    bs[4] = np.array([0.1, 0.1, 0.102])  # D33(phi): a step, then 0.2 %
    return FuzzyInertiaModel(PAPER_ENTRIES, 5, ranges, bs, np.zeros(172), {})


def test_steep_transitions_count_the_training_samples_inside():
    model = _steep_model()
    df = simulate_dataset("paper", dt=0.05)
    q = df[["phi", "theta", "psi"]].to_numpy()
    steep = steep_transitions(model, df)
    assert [r["partition"] for r in steep] == ["D23(phi)", "D33(phi)", "D33(phi)"]
    assert steep == model.steep_transitions(0.01, q=q)
    inside = np.sum((q[:, 0] >= steep[0]["lo"]) & (q[:, 0] <= steep[0]["hi"]))
    assert steep[0]["samples"] == inside


def test_the_steep_transition_warning_names_the_first_three():
    assert steep_transition_warning([]) is None
    record = {"partition": "D23(phi)", "lo": -0.2, "hi": -0.195, "width": 0.005, "samples": 2}
    one = steep_transition_warning([record])
    assert one.startswith(
        "1 membership transition(s) narrower than 1 % of the range: D23(phi) between -0.2 and "
        "-0.195 rad (0.5 % of its range, training samples inside: 2). "
    )
    assert "; ..." not in one
    four = steep_transition_warning([{**record, "partition": f"P{i}"} for i in range(4)])
    assert four.startswith("4 membership") and four.count(" between ") == 3
    assert "P2 between" in four and "P3" not in four and "; ...." in four
