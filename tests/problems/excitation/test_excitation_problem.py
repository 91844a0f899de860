"""The excitation-design problem: objectives, violations and failures of hand-made designs."""

from __future__ import annotations

import numpy as np
import pytest

import evo
from problems.excitation.assessment import Vehicle, assess_motion
from problems.excitation.design import ExcitationLimits, SineExcitation
from problems.excitation.information import information, reference_matrix, reference_penalty
from problems.excitation.problem import ExcitationProblem
from problems.quadrotor.physics import QuadrotorParams

LIMITS = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_angle=0.4, max_yaw=0.1, max_rate=1.0)
VEHICLE = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))


def _genes(problem, amplitudes, frequencies, phases):
    e = SineExcitation(
        np.array(amplitudes, dtype=float)[:, None],
        np.array(frequencies, dtype=float)[:, None],
        np.array(phases, dtype=float)[:, None],
        LIMITS.duration,
        LIMITS.dt,
    )
    return problem.codec.encode(e)


@pytest.fixture(scope="module")
def problem():
    return ExcitationProblem(LIMITS, VEHICLE, bits=10)


def test_a_gentle_design_is_feasible_and_scored_by_the_criteria_at_the_box(problem):
    genes = _genes(problem, [0.3, 0.3, 0.05], [0.2, 0.3, 0.1], [0.0, 1.0, 0.0])
    result = problem.evaluate(genes[None])
    assert result.violation[0] == 0.0 and not result.failed[0]
    q, dq, ddq = problem.excitation(genes).motion()
    box = np.array([[-0.4, 0.4], [-0.4, 0.4], [-0.1, 0.1]])
    expected = information(reference_matrix(q, dq, ddq, ranges=box), reference_penalty())
    np.testing.assert_allclose(result.objectives[0], [expected.d_criterion, expected.log10_cond])


def test_violations_add_the_normalised_angle_and_rate_excess(problem):
    # phi amplitude 0.4 at 0.9 Hz: rate 2 pi 0.9 0.4 = 2.26 rad/s against the limit 1
    genes = _genes(problem, [0.4, 0.1, 0.05], [0.9, 0.2, 0.1], [np.pi / 2, 0.0, 0.0])
    e = problem.excitation(genes)
    q, dq, ddq = e.motion()
    a = assess_motion(q, dq, ddq, LIMITS, VEHICLE)
    expected_rate = np.sum(np.maximum(0, np.abs(dq).max(axis=0) / 1.0 - 1))
    expected_angle = np.sum(np.maximum(0, np.abs(q).max(axis=0) / [0.4, 0.4, 0.1] - 1))
    assert expected_rate > 1.0
    np.testing.assert_allclose(a.rate_violation, expected_rate)
    np.testing.assert_allclose(a.angle_violation, expected_angle)
    np.testing.assert_allclose(problem.evaluate(genes[None]).violation[0], a.violation)


def test_a_constant_theta_is_a_failed_evaluation(problem):
    genes = _genes(problem, [0.3, 0.0, 0.05], [0.2, 0.3, 0.1], [0.0, 0.0, 0.0])
    result = problem.evaluate(genes[None])
    assert result.failed[0] and "theta is constant" in result.reasons[0]


def test_evaluation_does_not_depend_on_the_batch(problem):
    genes = np.random.default_rng(0).integers(1, 1024, size=(3, problem.layout.n_genes))
    together = problem.evaluate(genes)
    for j in range(3):
        alone = problem.evaluate(genes[j : j + 1])
        np.testing.assert_array_equal(alone.objectives[0], together.objectives[j])
        assert alone.violation[0] == together.violation[j]


def test_bad_objectives_are_refused():
    with pytest.raises(
        ValueError, match=r"objectives must be distinct names among d-optimal, condition"
    ):
        ExcitationProblem(LIMITS, VEHICLE, objectives=("d-optimal", "e-optimal"))


@pytest.mark.filterwarnings("ignore:ExcitationProblem. .* failed:RuntimeWarning")
def test_a_short_run_ends_with_feasible_designs_only(problem):
    result = evo.run(
        problem=problem,
        config=evo.preset("nsga2").replace(island_size=20),
        termination=evo.Termination(generations=4),
        seed=0,
    )
    assert len(result.front_genes)
    for genes in result.front_genes:
        assert problem.assess(problem.excitation(genes)).violation == 0.0


def test_with_a_ramp_psi_is_bound_about_it_its_rate_includes_it_and_the_rotors_see_it_all():
    limits = ExcitationLimits(
        duration=3.0, dt=0.1, terms=1, max_angle=0.4, max_yaw=0.1, max_rate=1.0,
        max_yaw_rate=2.0, yaw_ramp=True,
    )  # fmt: skip
    problem = ExcitationProblem(limits, VEHICLE, bits=10)
    e = SineExcitation(
        np.array([[0.3], [0.3], [0.05]]),
        np.array([[0.2], [0.3], [0.5]]),
        np.array([[0.0], [1.0], [0.0]]),
        3.0,
        0.1,
        yaw_rate=1.5,
    )
    a = problem.assess(e)
    q, dq, ddq = e.motion()
    t = np.arange(31) * 0.1
    # psi reaches 4.5 rad, but about the ramp only 0.05 <= max_yaw = 0.1
    assert np.abs(q[:, 2]).max() > 4.4
    np.testing.assert_allclose(a.max_angles[2], np.abs(0.05 * np.sin(np.pi * t)).max())
    assert a.angle_violation == 0.0
    # the yaw rate 1.5 + 0.05 pi = 1.66 rad/s is within max_yaw_rate = 2 although above max_rate
    assert 1.0 < a.max_rates[2] < 2.0 and a.rate_violation == 0.0
    # the rotors and the criteria see the whole motion, ramp included
    from problems.excitation.flyability import flyability

    rotors = flyability(q, dq, ddq, VEHICLE.params, VEHICLE.mixer)
    assert a.rotor_violation == rotors.violation and a.flyable_fraction == rotors.fraction
    box = np.array([[-0.4, 0.4], [-0.4, 0.4], [-0.1, 0.1]])
    expected = information(reference_matrix(q, dq, ddq, ranges=box), reference_penalty())
    assert a.information == expected
    # the yaw rate enters A (Coriolis and centripetal columns): without the ramp it differs
    without = problem.assess(SineExcitation(e.amplitudes, e.frequencies, e.phases, 3.0, 0.1))
    assert without.information.d_criterion != pytest.approx(expected.d_criterion, rel=1e-3)
    # a faster ramp breaks the yaw rate limit: excess (1.66 + 1) / 2 - 1
    fast = SineExcitation(e.amplitudes, e.frequencies, e.phases, 3.0, 0.1, yaw_rate=2.5)
    np.testing.assert_allclose(
        problem.assess(fast).rate_violation, (2.5 + 0.05 * np.pi) / 2.0 - 1.0, rtol=1e-6
    )
    # the genes carry the ramp
    genes = problem.codec.encode(e)
    assert genes.shape == (10,) and problem.excitation(genes).yaw_rate == pytest.approx(
        1.5, abs=2e-3
    )


def test_a_ramp_of_the_wrong_length_is_refused():
    q = np.zeros((5, 3))
    with pytest.raises(ValueError, match=r"yaw_ramp must have shape \(5,\), one value per sample"):
        assess_motion(q, q, q, LIMITS, VEHICLE, yaw_ramp=np.zeros(4))
