"""QuadrotorProblem: the Problem protocol, pickling, determinism, degenerate genomes."""

import pickle

import numpy as np
import pytest

from evo.problem import EvaluationResult, GenomeLayout, Problem, check_result
from problems.quadrotor.fuzzy.genes import uniform_genes
from problems.quadrotor.physics.data import simulate_dataset
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring.evaluation import WORST_OBJECTIVES, evaluate_chromosome


@pytest.fixture(scope="module")
def problem():
    return QuadrotorProblem.paper(dt=0.02, max_nfev=3)


def test_protocol_and_layout(problem):
    assert isinstance(problem, Problem)
    assert problem.layout == GenomeLayout(24, 16)
    assert problem.objective_names == ("mse", "max_abs_error", "log10_cond")
    assert QuadrotorProblem.paper(dt=0.05, memberships=3).layout == GenomeLayout(12, 16)


def test_evaluate_batch_matches_single_evaluations(problem):
    rng = np.random.default_rng(0)
    genes = rng.integers(0, 1 << 16, (3, 24))
    genes[1, 8:12] = 0  # degenerate: D23(phi) all zero
    res = check_result(problem.evaluate(genes), 3, problem)
    assert isinstance(res, EvaluationResult)
    assert res.genes is not None and res.genes.shape == (3, 24) and res.genes.dtype == np.int64
    assert np.all(np.isfinite(res.objectives)) and not res.failed.any()
    np.testing.assert_array_equal(res.objectives[1], WORST_OBJECTIVES)
    assert "D23(phi)" in res.reasons[1] and res.reasons[0] == res.reasons[2] == ""
    for b in (0, 2):
        ev = evaluate_chromosome(genes[b], problem.data, max_nfev=3)
        np.testing.assert_array_equal(res.objectives[b], ev.objectives)
        np.testing.assert_array_equal(res.genes[b], ev.genes)
    # rows are independent of the batch they are in
    alone = problem.evaluate(genes[2:3])
    np.testing.assert_array_equal(alone.objectives[0], res.objectives[2])


def test_refine_off_returns_no_genes(problem):
    df = simulate_dataset("paper", dt=0.02)
    p = QuadrotorProblem.from_dataset(df, refine=False)
    res = p.evaluate(uniform_genes()[None, :])
    assert res.genes is None
    assert res.objectives[0, 0] <= 5e-7 and res.objectives[0, 1] <= 0.005
    on = problem.evaluate(uniform_genes()[None, :])
    assert on.objectives[0, 0] <= res.objectives[0, 0]


def test_pickle_is_small_and_round_trips(problem):
    problem.evaluate(uniform_genes()[None, :])  # builds the lazy regression constants
    blob = pickle.dumps(problem)
    arrays = sum(a.nbytes for a in (problem.t, problem.q, problem.dq, problem.ddq, problem.tau))
    assert len(blob) < arrays + 4096  # arrays and options only
    clone = pickle.loads(blob)
    genes = np.random.default_rng(1).integers(0, 1 << 16, (2, 24))
    np.testing.assert_array_equal(
        clone.evaluate(genes).objectives, problem.evaluate(genes).objectives
    )


@pytest.mark.parametrize(
    ("genes", "word"),
    [
        (np.zeros((2, 23), dtype=np.int64), r"shape \(batch_size, 24\)"),
        (np.zeros((2, 24)), "integer"),
        (np.full((1, 24), 1 << 16), r"\[0, 65535\]"),
    ],
)
def test_bad_genes_raise(problem, genes, word):
    with pytest.raises(ValueError, match=word):
        problem.evaluate(genes)


def test_bad_options_raise():
    df = simulate_dataset("paper", dt=0.05)
    with pytest.raises(ValueError, match="max_nfev"):
        QuadrotorProblem.from_dataset(df, max_nfev=0)
    with pytest.raises(ValueError, match="jacobian"):
        QuadrotorProblem.from_dataset(df, jacobian="numeric")
    with pytest.raises(ValueError, match="refine"):
        QuadrotorProblem.from_dataset(df, refine="yes")
    with pytest.raises(ValueError, match="memberships"):
        QuadrotorProblem.from_dataset(df, memberships=4.5)
    with pytest.raises(ValueError, match="at least 81 samples"):
        QuadrotorProblem.from_dataset(df, memberships=6)  # 242 unknowns, 61 samples
