"""The design chosen from a run's front: the feasible member best on the chosen objective."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import evo
from problems.excitation.assessment import Vehicle
from problems.excitation.choice import NoFeasibleDesign, choose_design
from problems.excitation.design import ExcitationLimits
from problems.excitation.problem import ExcitationProblem
from problems.quadrotor.physics import QuadrotorParams

LIMITS = ExcitationLimits(duration=3.0, dt=0.1, terms=1, max_angle=0.4, max_yaw=0.1, max_rate=1.0)


@pytest.fixture(scope="module")
def run():
    problem = ExcitationProblem(LIMITS, Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)), bits=10)
    result = evo.run(
        problem=problem,
        config=evo.GAConfig(islands=1, island_size=12),
        termination=evo.Termination(generations=2),
        seed=4,
    )
    return problem, result


@pytest.mark.parametrize("select", ["d-optimal", "condition"])
def test_the_front_member_lowest_on_the_selected_objective_is_chosen(run, select):
    problem, result = run
    front = np.asarray(result.front_objectives)
    assert front.shape[0] >= 1
    best = min(range(front.shape[0]), key=lambda i: front[i, problem.objectives.index(select)])
    design = choose_design(problem, result, select)
    np.testing.assert_array_equal(design.genes, np.asarray(result.front_genes)[best])
    np.testing.assert_allclose(problem.evaluate(design.genes[None]).objectives[0], front[best])
    again = problem.assess(problem.excitation(design.genes))
    assert design.assessment.to_dict() == again.to_dict()
    assert design.assessment.violation == 0.0  # the front holds feasible designs only


def test_an_empty_front_or_an_unknown_objective_is_refused(run):
    problem, result = run
    empty = SimpleNamespace(
        front_genes=np.empty((0, problem.layout.n_genes)),
        front_objectives=np.empty((0, 2)),
        generations=3,
        evaluations=40,
    )
    with pytest.raises(NoFeasibleDesign, match="no feasible excitation after 3 generations \\(40"):
        choose_design(problem, empty, "d-optimal")
    with pytest.raises(ValueError, match="select must be one of the problem's objectives"):
        choose_design(problem, result, "prediction")
