"""The prediction (bias) criterion of excitation design, against an independent fit and model."""

from __future__ import annotations

import numpy as np
import pytest

from problems.excitation.assessment import Vehicle
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.information import REFERENCE_LAMBDA, reference_matrix, reference_penalty
from problems.excitation.prediction import RepresentativeFlights, prediction_error
from problems.excitation.problem import ExcitationProblem
from problems.quadrotor.fuzzy import (
    PAPER_ENTRIES,
    FuzzyInertiaModel,
    stack_torques,
    uniform_breakpoints,
)
from problems.quadrotor.physics import QuadrotorParams, inverse_dynamics
from problems.quadrotor.solve import DEFAULT_LAMBDAS

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
LIMITS = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_angle=0.4, max_yaw=0.1, max_rate=1.0)


def _motion(amplitudes, frequencies, phases, duration=4.0, dt=0.05):
    e = SineExcitation(
        np.array(amplitudes, dtype=float),
        np.array(frequencies, dtype=float),
        np.array(phases, dtype=float),
        duration,
        dt,
    )
    return e.motion()


CANDIDATE = _motion([[0.3, 0.1], [0.25, 0.1], [0.2, 0.05]], [[0.3, 0.7], [0.4, 0.9], [0.2, 0.5]],
                    [[0.0, 1.0], [0.5, 2.0], [1.0, 0.3]])  # fmt: skip
#: one flight inside the candidate's angle range, one beyond it (clamped memberships)
FLIGHTS = {
    "inside": _motion([[0.2], [0.15], [0.1]], [[0.45], [0.35], [0.25]], [[0.3], [1.1], [0.0]]),
    "beyond": _motion([[0.5], [0.45], [0.1]], [[0.2], [0.3], [0.25]], [[2.0], [0.4], [0.0]], 6.0),
}


def test_the_error_is_that_of_an_independent_fit_evaluated_as_a_fuzzy_model():
    q, dq, ddq = CANDIDATE
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    L = reference_penalty()
    got = 10.0 ** prediction_error(q, dq, ddq, flights, PARAMS, L)
    # independently: the regularised fit as one augmented least-squares problem (lstsq), and
    # the model's torques from its D(q) and dD/dq (Euler-Lagrange), not from the regression matrix
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    A = reference_matrix(q, dq, ddq, ranges=ranges)
    y = stack_torques(inverse_dynamics(q, dq, ddq, PARAMS))
    m = A.shape[0]
    weight = np.sqrt(REFERENCE_LAMBDA * np.mean(A * A))
    c = np.linalg.lstsq(
        np.vstack([A / np.sqrt(m), weight * L]),
        np.concatenate([y / np.sqrt(m), np.zeros(L.shape[0])]),
        rcond=None,
    )[0]
    bs = [uniform_breakpoints(5)] * 6
    model = FuzzyInertiaModel(PAPER_ENTRIES, 5, ranges, bs, c, {})
    err = np.concatenate(
        [model.torque(*f) - inverse_dynamics(*f, PARAMS) for f in FLIGHTS.values()]
    )
    tau = np.concatenate([inverse_dynamics(*f, PARAMS) for f in FLIGHTS.values()])
    want = np.linalg.norm(err) / np.linalg.norm(tau)
    assert got == pytest.approx(want, rel=1e-7)
    # the flight beyond the candidate's range is predicted worse than the one inside it
    one = {
        k: 10.0
        ** prediction_error(q, dq, ddq, RepresentativeFlights.from_arrays({k: v}), PARAMS, L)
        for k, v in FLIGHTS.items()
    }
    assert one["beyond"] > 2 * one["inside"]


def test_a_candidate_that_does_not_move_an_angle_gets_the_failure_value():
    q, dq, ddq = (a.copy() for a in CANDIDATE)
    q[:, 1], dq[:, 1], ddq[:, 1] = 0.1, 0.0, 0.0
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    assert prediction_error(q, dq, ddq, flights, PARAMS, reference_penalty()) == 3.0


@pytest.mark.parametrize(
    ("motions", "message"),
    [
        ({}, "expected at least one flight"),
        (
            {"short": (np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((4, 3)))},
            "'short': q, dq and ddq",
        ),
        (
            {"nan": (np.full((5, 3), np.nan), np.zeros((5, 3)), np.zeros((5, 3)))},
            "'nan': non-finite",
        ),
    ],
)
def test_bad_representative_flights_are_named(motions, message):
    with pytest.raises(ValueError, match=message):
        RepresentativeFlights.from_arrays(motions)


def test_the_design_problem_scores_candidates_by_it_and_fingerprints_the_flights():
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    vehicle = Vehicle(PARAMS)
    problem = ExcitationProblem(
        LIMITS, vehicle, ("prediction", "condition"), bits=10, representative=flights
    )
    assert problem.objective_names == ("log10_prediction_error", "log10_cond")
    rng = np.random.default_rng(3)
    genes = rng.integers(1, 1 << 10, (3, problem.codec.n_genes))
    result = problem.evaluate(genes)
    for j in range(3):
        q, dq, ddq = problem.excitation(genes[j]).motion()
        if not result.failed[j]:
            assert result.objectives[j, 0] == prediction_error(
                q, dq, ddq, flights, PARAMS, reference_penalty()
            )
            assert (
                result.objectives[j, 1]
                == problem.assess(problem.excitation(genes[j])).information.log10_cond
            )
    other = RepresentativeFlights.from_arrays({"inside": FLIGHTS["inside"]})
    moved = ExcitationProblem(LIMITS, vehicle, ("prediction",), bits=10, representative=other)
    assert problem.fingerprint()["representative"] != moved.fingerprint()["representative"]
    assert "representative" not in ExcitationProblem(LIMITS, vehicle, bits=10).fingerprint()
    with pytest.raises(ValueError, match="the prediction objective needs representative flights"):
        ExcitationProblem(LIMITS, vehicle, ("prediction",))
    with pytest.raises(ValueError, match="representative flights are only used by it"):
        ExcitationProblem(LIMITS, vehicle, ("condition",), representative=flights)


def test_the_set_of_flights_counts_not_their_order_nor_their_names():
    q, dq, ddq = CANDIDATE
    L = reference_penalty()
    forward = RepresentativeFlights.from_arrays(FLIGHTS)
    backward = RepresentativeFlights.from_arrays(
        {f"file-{k}.parquet": v for k, v in reversed(FLIGHTS.items())}
    )
    assert sorted(backward.names) == ["file-beyond.parquet", "file-inside.parquet"]
    assert prediction_error(q, dq, ddq, forward, PARAMS, L) == prediction_error(
        q, dq, ddq, backward, PARAMS, L
    )  # bit for bit
    assert forward.digest() == backward.digest()
    one = RepresentativeFlights.from_arrays({"inside": FLIGHTS["inside"]})
    assert one.digest() != forward.digest()


def test_a_problem_with_representative_flights_pickles_for_the_worker_backends():
    import pickle

    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    problem = ExcitationProblem(
        LIMITS, Vehicle(PARAMS), ("prediction",), bits=10, representative=flights
    )
    copy = pickle.loads(pickle.dumps(problem))
    genes = np.random.default_rng(5).integers(1, 1 << 10, (2, problem.codec.n_genes))
    np.testing.assert_array_equal(
        copy.evaluate(genes).objectives, problem.evaluate(genes).objectives
    )
    assert copy.fingerprint() == problem.fingerprint()


def _independent_expected_error(q, dq, ddq, lam, noise):
    """Bias plus the noise's share from the explicit linear map torques -> predictions (the
    pseudo-inverse of the augmented system), relative to the flights' torque norm."""
    L = reference_penalty()
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    A = reference_matrix(q, dq, ddq, ranges=ranges)
    y = stack_torques(inverse_dynamics(q, dq, ddq, PARAMS))
    m = A.shape[0]
    weight = np.sqrt(lam * np.mean(A * A))
    fit = np.linalg.pinv(np.vstack([A / np.sqrt(m), weight * L]))[:, :m] / np.sqrt(m)  # c = K y
    X = np.vstack([reference_matrix(*f, ranges=ranges) for f in FLIGHTS.values()])
    tau = np.concatenate([stack_torques(inverse_dynamics(*f, PARAMS)) for f in FLIGHTS.values()])
    sigma = noise * np.sqrt(np.mean(y * y))
    bias2 = np.sum((X @ (fit @ y) - tau) ** 2)
    share = sigma**2 * np.sum((X @ fit) ** 2)
    return np.sqrt(bias2 + share) / np.linalg.norm(tau), (X, fit, y, tau, sigma)


def test_with_noise_it_is_the_expected_error_of_the_fit_on_noisy_torques():
    """Against the explicit linear map from torques to predictions and a Monte Carlo average."""
    q, dq, ddq = CANDIDATE
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    L = reference_penalty()
    noise = 0.02
    got = 10.0 ** prediction_error(q, dq, ddq, flights, PARAMS, L, noise=noise)
    want, (X, fit, y, tau, sigma) = _independent_expected_error(q, dq, ddq, REFERENCE_LAMBDA, noise)
    assert got == pytest.approx(want, rel=1e-6)
    free = 10.0 ** prediction_error(q, dq, ddq, flights, PARAMS, L)
    assert free == pytest.approx(_independent_expected_error(q, dq, ddq, REFERENCE_LAMBDA, 0)[0])
    assert got > 1.05 * free  # the noise's share is not negligible here
    rng = np.random.default_rng(0)
    draws = [
        np.sum((X @ (fit @ (y + rng.normal(0.0, sigma, y.shape))) - tau) ** 2) for _ in range(400)
    ]
    assert np.sqrt(np.mean(draws)) / np.linalg.norm(tau) == pytest.approx(got, rel=0.05)


def test_with_strengths_to_choose_from_it_is_the_best_strengths_error():
    q, dq, ddq = CANDIDATE
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    grid = (1e-6, 1e-3, 1e-1)
    each = [_independent_expected_error(q, dq, ddq, lam, 0.02)[0] for lam in grid]
    got = 10.0 ** prediction_error(
        q, dq, ddq, flights, PARAMS, reference_penalty(), noise=0.02, lambdas=grid
    )
    assert got == pytest.approx(min(each), rel=1e-6)
    assert max(each) > 1.01 * min(each)  # the choice matters on this candidate


def test_the_design_problem_passes_the_noise_on_and_fingerprints_it():
    flights = RepresentativeFlights.from_arrays(FLIGHTS)
    vehicle = Vehicle(PARAMS)
    noisy = ExcitationProblem(
        LIMITS, vehicle, ("prediction",), bits=10, representative=flights, noise=0.01
    )
    genes = np.random.default_rng(8).integers(1, 1 << 10, (2, noisy.codec.n_genes))
    result = noisy.evaluate(genes)
    for j in range(2):
        if not result.failed[j]:
            q, dq, ddq = noisy.excitation(genes[j]).motion()
            assert result.objectives[j, 0] == prediction_error(
                q, dq, ddq, flights, PARAMS, reference_penalty(), noise=0.01,
                lambdas=DEFAULT_LAMBDAS,
            )  # fmt: skip
    free = ExcitationProblem(LIMITS, vehicle, ("prediction",), bits=10, representative=flights)
    assert noisy.fingerprint()["noise"] == 0.01 and "noise" not in free.fingerprint()
    with pytest.raises(ValueError, match="noise is only used by the prediction objective"):
        ExcitationProblem(LIMITS, vehicle, ("condition",), noise=0.01)
    for bad in (-0.1, float("nan"), True):
        with pytest.raises(ValueError, match="noise must be a non-negative fraction"):
            ExcitationProblem(LIMITS, vehicle, ("prediction",), representative=flights, noise=bad)
