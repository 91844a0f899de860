"""The GA on the grey-box's correction and its nested final choice (problems/quadrotor/greybox_ga.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_greybox import GIMBAL, case_data

from evo.config import Termination, preset
from evo.engine import run
from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.fuzzy.genes import GENE_MAX
from problems.quadrotor.greybox import CorrectionClass, fit_greybox
from problems.quadrotor.greybox_ga import GreyBoxGA
from problems.quadrotor.scoring import HoldoutSplit

LAMBDAS = (1e-5, 1e-2, 10.0)


@pytest.fixture(scope="module")
def plan():
    train, _ = case_data(GIMBAL, noise=0.01)
    return GreyBoxGA.build(train, lambdas=LAMBDAS, evaluation_samples=None)


def test_a_uniform_chromosome_scores_as_the_deterministic_greybox_scores_its_class(plan):
    """The fitness of the chromosome of a class on uniform knots is fit_greybox's lowest
    cross-validation error of that class on the inner part (an independent run of it)."""
    for cls in (CorrectionClass(2, 0), CorrectionClass(3, 1)):
        genes = plan.problem.genes_of(cls)
        decoded = plan.problem.correction(genes)
        assert decoded.consequent_order == cls.consequent_order
        assert set(decoded.knots) == {cls.knots}
        for b in decoded.breakpoints:  # uniform: k / (K - 1)
            np.testing.assert_allclose(b, np.arange(1, cls.knots - 1) / (cls.knots - 1))
        fit = fit_greybox(plan.inner, corrections=(cls,), lambdas=LAMBDAS, evaluation_samples=None)
        want = min(t.cv_mse for t in fit.trials if t.correction is not None)
        res = plan.problem.evaluate(genes[None, :])
        assert not res.failed[0]
        assert res.objectives[0, 0] == pytest.approx(want, rel=1e-9)
        assert res.objectives[0, 1] == plan.problem.scoring.n_correction(cls)


def test_the_initial_population_holds_the_deterministic_classes(plan):
    rows = plan.initial_genes
    assert rows.shape == (3, plan.problem.layout.n_genes)
    got = {
        (plan.problem.correction(g).knots[0], plan.problem.correction(g).consequent_order)
        for g in rows
    }
    assert got == {(2, 0), (2, 1), (3, 1)}


def test_a_knot_the_data_do_not_support_fails():
    """A knot at the edge of the range leaves an interval with no sample: the chromosome
    fails with the reason, as the deterministic grey-box skips such a class."""
    train, _ = case_data(GIMBAL, noise=0.01)
    g = GreyBoxGA.build(train, lambdas=LAMBDAS, evaluation_samples=None)
    genes = g.problem.genes_of(CorrectionClass(3, 1))
    n = g.problem.n_partitions
    # first partition's shape genes (a1, a2) -> breakpoint a1 / (a1 + a2): almost 0
    genes[n], genes[n + 1] = 1, GENE_MAX
    res = g.problem.evaluate(genes[None, :])
    assert res.failed[0] and "holds" in res.reasons[0] and np.isnan(res.objectives[0, 0])


def _run(plan):
    return run(
        problem=plan.problem,
        config=preset("nemes2016").replace(islands=1, island_size=8),
        termination=Termination(generations=2),
        seed=4,
        initial_genes=plan.initial_genes,
    )


def test_the_final_choice_is_the_better_on_the_outer_part(plan):
    """The nested choice against an independent computation of both outer-part errors: the
    deterministic grey-box fitted on the inner part, the GA best's class refitted there."""
    result = _run(plan)
    final = plan.final_model(result.front_genes, result.front_objectives)
    nested = final.selection["nested"]
    ref = fit_greybox(plan.inner, lambdas=LAMBDAS, evaluation_samples=None).model
    ref_mse = torque_errors(ref, plan.outer).mse
    assert nested["greybox"]["outer_mse"] == pytest.approx(ref_mse, rel=1e-9)
    ga_mse = nested["ga"]["outer_mse"]
    assert nested["chosen"] == ("ga" if ga_mse < ref_mse else "greybox")
    if nested["chosen"] == "greybox":  # what --method greybox delivers on all the data
        want = fit_greybox(plan.train, lambdas=LAMBDAS, evaluation_samples=None).model
        np.testing.assert_allclose(final.model.tensor, want.tensor, rtol=1e-9)
        assert final.index == -1
    else:
        assert final.index >= 0 and math.isfinite(final.objectives[0])
    # same seed, same front
    again = _run(plan)
    np.testing.assert_array_equal(again.front_genes, result.front_genes)


def test_options_are_checked():
    train, _ = case_data(GIMBAL, noise=0.01)
    with pytest.raises(ValueError, match="nested must be a single hold-out split"):
        GreyBoxGA.build(train, nested=HoldoutSplit())
    with pytest.raises(ValueError, match="lambdas must be positive"):
        GreyBoxGA.build(train, lambdas=(0.0,))
