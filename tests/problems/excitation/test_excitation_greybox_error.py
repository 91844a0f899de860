"""The criterion in the grey-box's class against independent computations: the grey-box's own fit
(``problems.quadrotor.greybox``) applied to every unit torque vector gives the estimator's linear
map, hence its exact expected error, and a Monte Carlo of noisy fits agrees with it."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from problems.excitation.baselines import flyable_baselines
from problems.excitation.choice import best_baseline, choose_design
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.greybox_error import (
    DESIGN_CANDIDATES,
    GreyBoxCandidate,
    greybox_error,
    greybox_expected_errors,
)
from problems.excitation.information import REFERENCE_CLASSES
from problems.excitation.prediction import (
    FAILED_LOG10_ERROR,
    RepresentativeFlights,
    prediction_error,
)
from problems.excitation.problem import ExcitationProblem
from problems.quadrotor.greybox import CorrectionClass, GreyBoxScore, refit_candidate
from problems.quadrotor.physics import QuadrotorParams, inverse_dynamics

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def _motion(amplitudes, frequencies, phases, duration, dt):
    return SineExcitation(
        np.array(amplitudes, float), np.array(frequencies, float), np.array(phases, float),
        duration, dt,
    ).motion()  # fmt: skip


CANDIDATE = _motion([[0.3, 0.1], [0.25, 0.1], [0.2, 0.05]], [[0.3, 0.7], [0.4, 0.9], [0.2, 0.5]],
                    [[0.0, 1.0], [0.5, 2.0], [1.0, 0.3]], 3.0, 0.1)  # fmt: skip
FLIGHTS = RepresentativeFlights.from_arrays({
    "inside": _motion([[0.2], [0.15], [0.1]], [[0.45], [0.35], [0.25]], [[0.3], [1.1], [0.0]],
                      4.0, 0.2),
    # beyond the candidate's angle range: the correction's memberships are clamped to it
    "beyond": _motion([[0.5], [0.45], [0.1]], [[0.2], [0.3], [0.25]], [[2.0], [0.4], [0.0]],
                      6.0, 0.2),
})  # fmt: skip
CANDIDATES = (GreyBoxCandidate(None), GreyBoxCandidate(CorrectionClass(2, 0), 0.1))


def _fit(tau, candidate, ranges):
    score = GreyBoxScore(candidate.correction, candidate.regularisation, 0.0)
    return refit_candidate(*CANDIDATE, tau, score, ranges)


def _flight_truth():
    return [inverse_dynamics(q, dq, ddq, PARAMS) for _, q, dq, ddq in FLIGHTS.motions]


@pytest.mark.parametrize("candidate", CANDIDATES, ids=["rigid", "correction"])
def test_expected_error_is_the_fits_linear_map(candidate):
    """The fit is linear in the torques: fitted on each unit torque vector it gives its map
    ``y -> X x(y)`` column by column, so ``E ||X x - t||^2 = ||X x(y0) - t||^2 + sigma^2
    ||map||_F^2`` exactly, computed here through the grey-box's refit and model."""
    q = CANDIDATE[0]
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    y0 = inverse_dynamics(*CANDIDATE, PARAMS)
    truth = _flight_truth()
    n = q.shape[0]
    squared = np.zeros(len(truth))
    for i in range(3 * n):
        unit = np.zeros(3 * n)
        unit[i] = 1.0
        model = _fit(unit.reshape(3, n).T, candidate, ranges)  # component-major rows
        for j, (_, fq, fdq, fddq) in enumerate(FLIGHTS.motions):
            squared[j] += np.sum(model.torque(fq, fdq, fddq) ** 2)
    exact = _fit(y0, candidate, ranges)
    bias = [
        np.sum((exact.torque(fq, fdq, fddq) - t) ** 2)
        for (_, fq, fdq, fddq), t in zip(FLIGHTS.motions, truth, strict=True)
    ]
    noise = 0.02
    sigma2 = noise**2 * np.mean(y0**2)
    got = greybox_expected_errors(CANDIDATE, FLIGHTS, PARAMS, noise, candidate)
    np.testing.assert_allclose(got.norm, [np.sum(t**2) for t in truth], rtol=1e-12)
    np.testing.assert_allclose(got.variance, sigma2 * squared, rtol=1e-7)
    # a rigid vehicle: the ridge pulls the correction toward its true value, zero, so no bias
    assert max(bias) < 1e-20 * min(got.norm) and max(got.bias) < 1e-20 * min(got.norm)
    assert np.all(got.variance > 0)


def test_a_monte_carlo_of_noisy_fits_agrees():
    """Noise of ``noise`` times the candidate's torque RMS, as the benchmark draws it."""
    candidate = CANDIDATES[1]
    q = CANDIDATE[0]
    ranges = np.column_stack([q.min(axis=0), q.max(axis=0)])
    y0 = inverse_dynamics(*CANDIDATE, PARAMS)
    truth = _flight_truth()
    rng = np.random.default_rng(5)
    noise, draws = 0.01, 400
    squared = np.zeros(len(truth))
    for _ in range(draws):
        model = _fit(y0 + rng.normal(0.0, noise * np.sqrt(np.mean(y0**2)), y0.shape), candidate,
                     ranges)  # fmt: skip
        for j, (_, fq, fdq, fddq) in enumerate(FLIGHTS.motions):
            squared[j] += np.sum((model.torque(fq, fdq, fddq) - truth[j]) ** 2) / draws
    got = greybox_expected_errors(CANDIDATE, FLIGHTS, PARAMS, noise, candidate)
    # a mean of 400 squared errors: its relative standard error is at most sqrt(2 / 400) = 7 %
    np.testing.assert_allclose(squared, got.bias + got.variance, rtol=0.25)


def test_the_criterion_is_the_mean_log_over_candidates_and_flights():
    logs = [
        np.log10(greybox_expected_errors(CANDIDATE, FLIGHTS, PARAMS, 0.01, c).relative())
        for c in CANDIDATES
    ]
    got = greybox_error(*CANDIDATE, FLIGHTS, PARAMS, 0.01, CANDIDATES)
    assert got == pytest.approx(float(np.mean(logs)), rel=1e-12)
    # twice the noise, twice every error (no bias): the log rises by log10(2)
    twice = greybox_error(*CANDIDATE, FLIGHTS, PARAMS, 0.02, CANDIDATES)
    assert twice - got == pytest.approx(math.log10(2.0), abs=1e-9)
    assert [c.correction is None for c in DESIGN_CANDIDATES] == [True, False, False, False]


def test_a_flight_without_information_fails_and_bad_candidates_are_refused():
    q, dq, ddq = CANDIDATE
    flat = (q * [1, 0, 1], dq * [1, 0, 1], ddq * [1, 0, 1])  # theta constant
    assert greybox_error(*flat, FLIGHTS, PARAMS, 0.01) == FAILED_LOG10_ERROR
    with pytest.raises(ValueError, match="regularisation inf"):
        GreyBoxCandidate(None, 1.0)
    with pytest.raises(ValueError, match="positive finite"):
        GreyBoxCandidate(CorrectionClass(2, 0), math.inf)
    with pytest.raises(ValueError, match="at least one"):
        greybox_error(*CANDIDATE, FLIGHTS, PARAMS, 0.01, ())


def test_the_design_problem_in_the_greybox_class():
    limits = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_yaw=0.05, max_frequency=0.4)
    problem = ExcitationProblem(
        limits, objectives=("prediction",), representative=FLIGHTS, noise=0.01,
        model_class="greybox",
    )  # fmt: skip
    genes = np.full((1, problem.codec.n_genes), 2000)
    result = problem.evaluate(genes)
    motion = problem.excitation(genes[0]).motion()
    assert result.objectives[0, 0] == greybox_error(*motion, FLIGHTS, problem.vehicle.params, 0.01)
    assert (
        problem.reference.family == "bspline4" and problem.fingerprint()["model_class"] == "greybox"
    )
    rigid = ExcitationProblem(
        limits, objectives=("prediction",), representative=FLIGHTS, noise=0.01,
        model_class="rigid-body",
    )  # fmt: skip
    want = greybox_error(*motion, FLIGHTS, problem.vehicle.params, 0.01, DESIGN_CANDIDATES[:1])
    assert rigid.evaluate(genes).objectives[0, 0] == want != result.objectives[0, 0]
    with pytest.raises(ValueError, match="noise must be > 0"):
        ExcitationProblem(limits, objectives=("prediction",), representative=FLIGHTS,
                          model_class="greybox")  # fmt: skip


def _both_objectives():
    limits = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_yaw=0.05, max_frequency=0.4)
    return limits, ExcitationProblem(
        limits, objectives=("prediction", "uniform-ls"), representative=FLIGHTS, noise=0.01,
        model_class="greybox",
    )  # fmt: skip


def test_the_uniform_ls_objective_and_the_product_choice():
    limits, problem = _both_objectives()
    rng = np.random.default_rng(3)
    genes = rng.integers(500, 4000, size=(3, problem.codec.n_genes))
    objectives = problem.evaluate(genes).objectives
    ls = REFERENCE_CLASSES["bspline-ls"]
    for g, row in zip(genes, objectives, strict=True):
        motion = problem.excitation(g).motion()
        want = prediction_error(
            *motion, FLIGHTS, problem.vehicle.params, ls.penalty(), noise=0.01, reference=ls
        )
        assert row[1] == pytest.approx(want, rel=1e-12)
        assert row[0] == greybox_error(*motion, FLIGHTS, problem.vehicle.params, 0.01)
    # a front where each objective alone picks another member than their product does
    front = np.array([[-3.0, 0.0], [-2.5, -2.0], [0.0, -2.2]])
    result = SimpleNamespace(
        front_genes=genes, front_objectives=front, generations=1, evaluations=3
    )
    np.testing.assert_array_equal(choose_design(problem, result, "product").genes, genes[1])
    np.testing.assert_array_equal(choose_design(problem, result, "prediction").genes, genes[0])
    np.testing.assert_array_equal(choose_design(problem, result, "uniform-ls").genes, genes[2])
    only = ExcitationProblem(
        limits, objectives=("prediction",), representative=FLIGHTS, noise=0.01
    )  # fmt: skip
    with pytest.raises(ValueError, match="needs the objectives prediction and uniform-ls"):
        choose_design(only, result, "product")


def test_the_baselines_choice_is_the_best_worse_ratio_to_the_best_flyable_baseline():
    limits, problem = _both_objectives()
    ls, params = REFERENCE_CLASSES["bspline-ls"], problem.vehicle.params
    values = np.array([
        (greybox_error(b.q, b.dq, b.ddq, FLIGHTS, params, 0.01),
         prediction_error(b.q, b.dq, b.ddq, FLIGHTS, params, ls.penalty(), noise=0.01,
                          reference=ls))
        for b in flyable_baselines(limits, problem.vehicle).values()
    ])  # fmt: skip
    best = values.min(axis=0)
    np.testing.assert_allclose(best_baseline(problem), best, rtol=1e-12)
    genes = np.arange(3 * problem.codec.n_genes).reshape(3, -1)
    # log10 ratios to the best baseline: the larger is -0.2, -0.3, -0.05; the sums -0.8, -0.6,
    # -0.55: "baselines" takes the second member, "product" the first
    front = best + np.array([[-0.2, -0.6], [-0.3, -0.3], [-0.5, -0.05]])
    result = SimpleNamespace(
        front_genes=genes, front_objectives=front, generations=1, evaluations=3
    )
    np.testing.assert_array_equal(choose_design(problem, result, "baselines").genes, genes[1])
    np.testing.assert_array_equal(choose_design(problem, result, "product").genes, genes[0])
