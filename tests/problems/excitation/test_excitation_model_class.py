"""The criteria in the default identification's model class (cubic B-splines, 2 knots, every
entry on phi and theta): its regression matrix and the expected error, against independent
computations."""

from __future__ import annotations

import numpy as np
import pytest

import problems.excitation.prediction as prediction
from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.information import REFERENCE_CLASSES, ReferenceClass
from problems.excitation.prediction import RepresentativeFlights, prediction_error
from problems.excitation.problem import ExcitationProblem
from problems.quadrotor.fuzzy import FULL_ENTRIES, FuzzyInertiaModel, uniform_breakpoints
from problems.quadrotor.physics import QuadrotorParams, inverse_dynamics
from problems.quadrotor.solve import DEFAULT_LAMBDAS

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
SMOOTH = REFERENCE_CLASSES["smooth"]


def _motion(amplitudes, frequencies, phases, duration=4.0, dt=0.05):
    return SineExcitation(
        np.array(amplitudes, float), np.array(frequencies, float), np.array(phases, float),
        duration, dt,
    ).motion()  # fmt: skip


CANDIDATE = _motion([[0.3, 0.1], [0.25, 0.1], [0.2, 0.05]], [[0.3, 0.7], [0.4, 0.9], [0.2, 0.5]],
                    [[0.0, 1.0], [0.5, 2.0], [1.0, 0.3]])  # fmt: skip
FLIGHTS = {
    "inside": _motion([[0.2], [0.15], [0.1]], [[0.45], [0.35], [0.25]], [[0.3], [1.1], [0.0]]),
    "beyond": _motion([[0.5], [0.45], [0.1]], [[0.2], [0.3], [0.25]], [[2.0], [0.4], [0.0]], 6.0),
}


def _model(c, ranges):
    return FuzzyInertiaModel(
        FULL_ENTRIES, 2, ranges, [uniform_breakpoints(2)] * 12, c, {}, family="bspline4"
    )


def test_the_smooth_class_is_the_identifications_default_on_noisy_flights():
    assert SMOOTH == ReferenceClass("bspline4", 2, FULL_ENTRIES, 1)
    assert SMOOTH.to_dict() == {
        "family": "bspline4", "knots": 2, "entries": "full", "consequent_order": 1,
    }  # fmt: skip
    assert SMOOTH.penalty().shape[1] == 6 * 16 * 3  # 4 x 4 rules, 3 consequents each, 6 entries


def test_its_matrix_gives_the_torques_of_the_fuzzy_model():
    q, dq, ddq = CANDIDATE
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    c = np.random.default_rng(0).normal(size=SMOOTH.penalty().shape[1])
    A = SMOOTH.matrix(q, dq, ddq, ranges)
    # the model's torques come from D(q) and dD/dq (Euler-Lagrange), not from the matrix
    np.testing.assert_allclose(
        A @ c, np.asarray(_model(c, ranges).torque(q, dq, ddq)).T.reshape(-1), atol=1e-10
    )


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_the_expected_error_is_that_of_an_explicit_computation(noise):
    q, dq, ddq = CANDIDATE
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    L = SMOOTH.penalty()
    got = 10.0 ** prediction_error(
        q, dq, ddq, flights, PARAMS, L, noise=noise, lambdas=DEFAULT_LAMBDAS, reference=SMOOTH
    )
    # independently: each strength's normal matrix inverted, the fit's model evaluated on the
    # flights as a fuzzy model, the noise's share by the trace formula
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    A = SMOOTH.matrix(q, dq, ddq, ranges)
    y = np.ascontiguousarray(inverse_dynamics(q, dq, ddq, PARAMS).T).reshape(-1)
    m = A.shape[0]
    X = np.vstack([SMOOTH.matrix(*f, ranges) for f in FLIGHTS.values()])
    tau = np.concatenate([inverse_dynamics(*f, PARAMS) for f in FLIGHTS.values()])
    sigma2 = noise**2 * np.mean(y**2)
    best = np.inf
    for lam in DEFAULT_LAMBDAS:
        G = A.T @ A / m + lam * np.mean(A * A) * L.T @ L
        c = np.linalg.solve(G, A.T @ y / m)
        Gi = np.linalg.inv(G)  # only in the noise's share, which is small where G is ill posed
        model = _model(c, ranges)
        err = np.concatenate([model.torque(*f) for f in FLIGHTS.values()]) - tau
        squared = np.sum(err**2) + sigma2 / m**2 * np.trace(Gi @ A.T @ A @ Gi @ X.T @ X)
        best = min(best, squared)
    assert got == pytest.approx(np.sqrt(best) / np.linalg.norm(tau), rel=1e-5)


def test_the_factor_path_agrees_with_the_eigenvector_path(monkeypatch):
    q, dq, ddq = CANDIDATE
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    kw = {"noise": 0.01, "lambdas": DEFAULT_LAMBDAS, "reference": SMOOTH}
    fast = prediction_error(q, dq, ddq, flights, PARAMS, SMOOTH.penalty(), **kw)
    monkeypatch.setattr(prediction, "_by_eigenvectors", lambda *a: None)
    slow = prediction_error(q, dq, ddq, flights, PARAMS, SMOOTH.penalty(), **kw)
    assert 10**fast == pytest.approx(10**slow, rel=1e-5)


def test_the_problem_skips_the_criterion_of_infeasible_candidates_only_when_told():
    limits = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_angle=0.4, max_yaw=0.1)
    flights = RepresentativeFlights.from_arrays({"inside": FLIGHTS["inside"]})
    kw = {"representative": flights, "bits": 10, "model_class": "smooth"}
    vehicle = Vehicle(PARAMS)
    scored = ExcitationProblem(limits, vehicle, ("prediction", "d-optimal"), **kw)
    skipped = ExcitationProblem(
        limits, vehicle, ("prediction", "d-optimal"), score_infeasible=False, **kw
    )
    genes = np.random.default_rng(4).integers(1, 1 << 10, (8, scored.codec.n_genes))
    a, b = scored.evaluate(genes), skipped.evaluate(genes)
    feasible = (a.violation == 0) & ~a.failed
    assert feasible.any() and (~feasible & ~a.failed).any()
    np.testing.assert_array_equal(a.objectives[feasible], b.objectives[feasible])
    assert (b.objectives[~feasible & ~a.failed, 0] == prediction.FAILED_LOG10_ERROR).all()
    np.testing.assert_array_equal(a.violation, b.violation)
    assert scored.fingerprint()["model_class"] == "smooth"
    with pytest.raises(ValueError, match="model_class must be one of paper, smooth"):
        ExcitationProblem(limits, vehicle, model_class="bspline")
