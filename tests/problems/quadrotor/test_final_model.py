"""The final-model step: the front's best member, refitted; one recipe for every caller."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.final_model import NoUsableModel, front_best, method_summary
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.physics import dataset_arrays, simulate_dataset
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring import evaluate_generalising, refit_model


@pytest.fixture(scope="module")
def flight():
    return simulate_dataset("paper", dt=0.02)


def test_front_best_is_the_lowest_first_objective_among_finite_rows():
    rng = np.random.default_rng(3)
    front = rng.uniform(size=(30, 3))
    front[4] = [-1.0, np.nan, 0.0]  # lowest first objective, but a failed member
    front[7, 0] = np.inf
    finite = [i for i in range(30) if np.all(np.isfinite(front[i]))]
    expected = min(finite, key=lambda i: front[i, 0])  # brute force
    assert front_best(front) == expected
    assert front_best(np.full((3, 3), np.nan)) is None
    assert front_best(np.empty((0, 3))) is None


def test_generalising_final_model_refits_the_chosen_member_at_its_strength(flight):
    problem = QuadrotorProblem.generalising(flight, refine=False)
    uniform = uniform_genes(problem.data.n_partitions, problem.memberships)
    shifted = np.maximum(uniform - 20000, 1)
    genes = np.stack([shifted, uniform])
    objectives = np.array([problem.evaluate_one(g).objectives for g in genes])
    final = problem.final_model(genes, objectives, {"seed": 5})
    best = int(np.argmin(objectives[:, 0]))
    assert final.index == best
    assert_allclose(final.objectives, objectives[best])
    # the recipe by hand: the strength chosen again without refinement, refitted on all data
    chosen = evaluate_generalising(genes[best], problem.split_data, refine=False)
    by_hand = refit_model(genes[best], problem.split_data, chosen.regularisation)
    _, q, dq, ddq, _ = dataset_arrays(flight)
    assert_allclose(final.model.torque(q, dq, ddq), by_hand.torque(q, dq, ddq))
    assert final.selection["regularisation"] == chosen.regularisation
    assert final.selection["mse"] == pytest.approx(objectives[best, 0])
    assert final.model.provenance["seed"] == 5
    assert final.model.provenance["genes"] == genes[best].tolist()


def test_paper_final_model_has_the_training_error_of_its_objectives(flight):
    problem = QuadrotorProblem.from_dataset(flight, refine=False)
    genes = uniform_genes(problem.data.n_partitions, problem.memberships)
    objectives = problem.evaluate_one(genes).objectives
    final = problem.final_model(genes[None], objectives[None])
    assert final.selection is None
    errors = torque_errors(final.model, flight)
    assert errors.mse == pytest.approx(objectives[0], rel=1e-9)
    assert errors.max_abs == pytest.approx(objectives[1], rel=1e-9)


@pytest.mark.parametrize("method", ["paper", "generalising"])
def test_a_degenerate_chromosome_or_a_failed_front_is_no_usable_model(flight, method):
    build = (
        QuadrotorProblem.generalising if method == "generalising" else QuadrotorProblem.from_dataset
    )
    problem = build(flight, refine=False)
    zeros = np.zeros((1, problem.layout.n_genes), dtype=np.int64)
    with pytest.raises(NoUsableModel, match=r"D13\(theta\) has all-zero genes"):
        problem.final_model(zeros, np.zeros((1, 3)))
    with pytest.raises(NoUsableModel, match="every front member failed"):
        problem.final_model(zeros, np.full((1, 3), np.nan))


def test_the_method_summary_says_how_the_run_scored(flight):
    from problems.quadrotor.scoring import HoldoutSplit, StructureSearch
    from problems.quadrotor.solve import Regulariser

    paper = QuadrotorProblem.from_dataset(flight, refine=False)
    assert method_summary(paper, None) == {
        "name": "paper",
        "objectives": ["mse", "max_abs_error", "log10_cond"],
    }
    split = HoldoutSplit(blocks=4)
    dense = simulate_dataset("paper", dt=0.005)
    problem = QuadrotorProblem.from_dataset(
        dense,
        refine=False,
        holdout=split,
        regulariser=Regulariser("ridge", (1e-3, 1e-2)),
        structure=StructureSearch(2, 4),
        evaluation_samples=300,
    )
    s = method_summary(problem, {"regularisation": 1e-2})
    assert s["name"] == "generalising" and s["objectives"] == list(problem.objective_names)
    assert s["holdout"] == split.to_dict()
    assert s["regularisation"] == {"penalty": "ridge", "lambdas": [1e-3, 1e-2], "chosen": 1e-2}
    assert s["structure_search"] == {"min_memberships": 2, "max_memberships": 4}
    assert s["evaluation_samples"] == 300 < len(dense)
    every = QuadrotorProblem.from_dataset(flight, refine=False, holdout=split)
    assert method_summary(every, None)["evaluation_samples"] is None
    assert method_summary(every, None)["regularisation"]["chosen"] is None
