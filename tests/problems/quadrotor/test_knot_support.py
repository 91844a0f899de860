"""No membership transition without training samples (problems/quadrotor/fuzzy/support.py;
issue 29 item 4): the B-spline scoring rejects knots the data do not support, and the default
path (the smooth-class GA) never delivers a model with such an interval."""

import numpy as np
import pytest
from test_model_class import _flight

from evo.config import Termination, preset
from evo.engine import run
from problems.quadrotor.fuzzy.entry_structure import parse_entries
from problems.quadrotor.fuzzy.genes import GENE_MAX, uniform_genes
from problems.quadrotor.fuzzy.support import (
    interval_counts,
    min_interval_samples,
    unsupported_interval,
)
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring import StructureSearch, evaluate_generalising
from problems.quadrotor.scoring.evaluation import evaluate_with_fit
from problems.quadrotor.scoring.generalising import _fit, _projection
from problems.quadrotor.smooth_ga import SmoothGA

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


def test_interval_counts_match_a_count_by_hand():
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = np.sort(np.concatenate([rng.random(60), [0.0, 1.0]]))
        b = np.sort(rng.choice(np.concatenate([x, rng.random(5)]), size=rng.integers(0, 5)))
        knots = np.concatenate([[0.0], b, [1.0]])
        expected = []
        for j in range(len(knots) - 1):
            last = j == len(knots) - 2
            inside = [v for v in x if knots[j] <= v and (v < knots[j + 1] or last)]
            # a sample on an interior knot belongs to the right interval, x = 1 to the last
            if not last:
                inside = [v for v in inside if v < knots[j + 1]]
            expected.append(len(inside))
        np.testing.assert_array_equal(interval_counts(x, b), expected)
        assert interval_counts(x, b).sum() == x.size


def test_coincident_knots_and_small_shares_are_reported():
    x = np.linspace(0, 1, 201)
    assert min_interval_samples(201) == 3 and min_interval_samples(50) == 1
    assert unsupported_interval(["D22(phi)"], [x], [np.array([0.3, 0.6])]) == ""
    reason = unsupported_interval(["D22(phi)"], [x], [np.array([0.3, 0.3])])
    assert "[0.3, 0.3] of D22(phi)" in reason and "holds 0 of 201" in reason
    # 0.300 to 0.305 holds one sample (0.300), fewer than 1 % of 201
    assert "holds 1 of 201" in unsupported_interval(["D13(theta)"], [x], [np.array([0.3, 0.305])])


@pytest.fixture(scope="module")
def gap_flight():
    """A flight whose roll never visits the middle fifth of its range."""
    train = _flight(PARAMS, n=500, noise=0.01)
    phi = train["phi"].to_numpy()
    x = (phi - phi.min()) / (phi.max() - phi.min())
    return train[(x < 0.4) | (x > 0.6)].reset_index(drop=True)


ENTRIES = parse_entries("D11=,D12=,D13=theta,D22=phi,D23=phi,D33=theta")


def _problem(train, knots, family="bspline4"):
    return QuadrotorProblem.generalising(train, family=family, memberships=knots, entries=ENTRIES)


def test_a_bspline_chromosome_with_an_empty_interval_is_degenerate(gap_flight):
    problem = _problem(gap_flight, 4)
    n = problem.data.n_partitions
    # eq. 18: a = (0.2, 0.5, 0.3) puts the knots at 0.2 and 0.7, around the gap: supported
    supported = np.tile(np.array([20, 50, 30]) * GENE_MAX // 100, n)
    assert not evaluate_generalising(supported, problem.split_data, refine=False).degenerate
    # a = (0.45, 0.1, 0.45): knots at 0.45 and 0.55, an interval inside the gap of phi
    genes = np.tile(np.array([45, 10, 45]) * GENE_MAX // 100, n)
    ev = evaluate_generalising(genes, problem.split_data, refine=False)
    assert ev.degenerate
    # the first partition on phi (D13(theta) has samples there) is named, with its count
    assert "of D22(phi)" in ev.reason and "holds 0 of" in ev.reason
    # the paper's family is not checked: the same genes are scored as before
    zadeh = _problem(gap_flight, 4, family="zadeh")
    assert not evaluate_generalising(genes, zadeh.split_data, refine=False).degenerate
    # and the class search scores a uniform class with an interval in the gap as unusable
    five = _problem(gap_flight, 6)  # knots 0, 0.2, 0.4, 0.6, 0.8, 1: [0.4, 0.6] is the gap
    uniform = evaluate_generalising(uniform_genes(n, 6), five.split_data, refine=False)
    assert uniform.degenerate and "[0.4, 0.6] of D22(phi)" in uniform.reason


def test_a_refined_point_the_data_do_not_support_is_not_kept(gap_flight):
    data = _problem(gap_flight, 3).split_data
    genes = np.tile(np.array([25, 75]) * GENE_MAX // 100, data.full.n_partitions)

    def evaluate(unsupported):
        return evaluate_with_fit(
            genes,
            data.group_sizes,
            data.full.regression.partition_names,
            lambda bs, above=None: _fit(data, bs, "normal", above),
            lambda system: _projection(system, "kaufman", "normal"),
            max_nfev=8,
            unsupported=unsupported,
        )

    assert evaluate(None).refined  # the refinement moves the knots and is kept ...
    seen: list = []

    def only_the_start(bs):  # ... unless the data support only the start's knots
        key = b"".join(b.tobytes() for b in bs)
        seen.append(key)
        return "" if key == seen[0] else "not supported"

    kept = evaluate(only_the_start)
    assert len(seen) == 2  # the start and the rounded refined point were checked
    assert not kept.refined and not kept.degenerate
    np.testing.assert_array_equal(kept.objectives, kept.start_objectives)
    np.testing.assert_array_equal(kept.genes, genes)


def test_the_default_path_delivers_no_interval_without_training_samples(gap_flight):
    sga = SmoothGA.build(gap_flight, knots=StructureSearch(2, 4), refine=False)
    n = sga.problem.data.n_partitions
    assert any(m == 0 for _, m in sga.problem.data.regression.partitions)  # a partition on phi
    # the GA's problem rejects a chromosome with knots in the gap ...
    gap = sga.knots.chromosome((4,) * n, np.tile(np.array([45, 10, 45]) * GENE_MAX // 100, n))
    ev = sga.problem.evaluate_one(gap)
    assert ev.degenerate and "holds 0 of" in ev.reason
    # ... and the final choice rejects one even if a front claimed it was the best
    ref = sga.reference_genes
    objectives = sga.problem.evaluate_one(ref).objectives
    front = np.vstack([gap, ref])
    final = sga.final_model(front, np.vstack([objectives * 0.5, objectives]))
    nested = final.selection["nested"]
    assert "holds 0 of" in nested["ga"]["unsupported"] and nested["chosen"] == "class_search"
    # a GA run's delivered model: every knot interval holds its share of the training samples
    result = run(
        problem=sga.problem,
        config=preset("nemes2016"),
        termination=Termination(generations=2),
        seed=1,
        initial_genes=sga.initial_genes,
    )
    for model in (final.model, sga.final_model(result.front_genes, result.front_objectives).model):
        q = gap_flight[["phi", "theta", "psi"]].to_numpy()
        inputs = [m for e in model.entries for m in e.inputs]
        for m, b in zip(inputs, model.breakpoints, strict=True):
            lo, hi = model.ranges[m]
            counts = interval_counts(np.sort((q[:, m] - lo) / (hi - lo)), b)
            assert counts.min() >= min_interval_samples(len(q)), (m, b, counts)
