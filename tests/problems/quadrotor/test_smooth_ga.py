"""The smooth-class GA's plan and its nested final choice (problems/quadrotor/smooth_ga.py)."""

import numpy as np
import pytest
from test_model_class import _flight

from evo.config import Termination, preset
from evo.engine import run
from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.fuzzy.genes import split_groups
from problems.quadrotor.fuzzy.partitions import breakpoints, uniform_breakpoints
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.scoring import HoldoutSplit, StructureSearch
from problems.quadrotor.smooth_ga import NESTED_SPLIT, SmoothGA

PARAMS = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)


@pytest.fixture(scope="module")
def plan():
    train = _flight(PARAMS, n=400, noise=0.01)
    return SmoothGA.build(train, knots=StructureSearch(2, 3), refine=False)


def test_the_nested_split_leaves_the_outer_part_to_neither_search(plan):
    inner_t, outer_t = plan.inner["t"].to_numpy(), plan.outer["t"].to_numpy()
    assert not set(inner_t) & set(outer_t)
    assert len(outer_t) == 80  # 2 of 10 blocks of 400 samples
    # the guard gap: no inner sample within 0.25 s of the outer part
    assert np.min(np.abs(inner_t[:, None] - outer_t[None, :])) > 0.25 - 1e-9
    # the class search and the GA see the inner part only
    assert plan.problem.q.shape[0] == len(inner_t)
    assert plan.choice.best.problem.q.shape[0] == len(inner_t)


def test_the_initial_population_holds_the_class_searchs_point(plan):
    genes = plan.initial_genes
    assert genes.shape == (1, plan.problem.layout.n_genes)
    n = plan.problem.data.n_partitions
    structure, active = plan.knots.decode(genes[0], n)
    k = plan.choice.best.model_class.knots
    assert structure == (k,) * n
    for a in split_groups(active, [k - 1] * n):
        np.testing.assert_allclose(breakpoints(a), uniform_breakpoints(k), atol=1e-12)
    # scored as the GA scores it (refinement off here), it is the class search's own score
    ev = plan.problem.evaluate_one(genes[0])
    assert ev.objectives[0] == pytest.approx(plan.choice.best.cv_mse, rel=1e-9)


def test_the_final_choice_is_the_better_on_the_outer_part_refitted_on_all(plan):
    result = run(
        problem=plan.problem,
        config=preset("nemes2016"),
        termination=Termination(generations=1),
        seed=0,
        initial_genes=plan.initial_genes,
    )
    final = plan.final_model(result.front_genes, result.front_objectives)
    nested = final.selection["nested"]
    ref = plan.reference_genes
    ref_model, _ = plan.problem.model_of(ref)
    assert nested["class_search"]["outer_mse"] == torque_errors(ref_model, plan.outer).mse
    ga_mse = nested["ga"]["outer_mse"]
    assert nested["chosen"] == ("ga" if ga_mse < nested["class_search"]["outer_mse"] else
                                "class_search")  # fmt: skip
    if final.index >= 0:  # the GA's chromosome refitted on all the training data
        chosen = result.front_genes[final.index]
        np.testing.assert_array_equal(final.genes, chosen)
        full_model, _ = plan.full_problem().model_of(chosen)
    else:  # the class search run again on all the training data
        full_model = plan.full_class_search().model
    np.testing.assert_array_equal(final.model.consequents, full_model.consequents)
    assert final.model.family.spec == "bspline4"
    assert final.model.provenance["nested"]["chosen"] == nested["chosen"]


def test_a_tie_goes_to_the_class_search(plan):
    # a front holding only the class search's own point (as the GA's generation 0 does) predicts
    # the outer part exactly as well: the seed-free reference is kept, the front's row is not
    ref = plan.reference_genes
    objectives = plan.problem.evaluate_one(ref).objectives
    final = plan.final_model(ref[None, :], objectives[None, :])
    nested = final.selection["nested"]
    assert nested["ga"]["outer_mse"] == nested["class_search"]["outer_mse"]
    assert nested["chosen"] == "class_search" and final.index == -1


def test_a_trusted_class_search_delivers_its_choice_on_all_the_training_data(plan):
    # the outer part chose the procedure; the class search's knots and entries are then chosen
    # again on every training sample, independently of the inner part's choice
    ref = plan.reference_genes
    final = plan.final_model(ref[None, :], plan.problem.evaluate_one(ref).objectives[None, :])
    from problems.quadrotor.class_search import search_model_class

    alone = search_model_class(plan.train)  # the class search on all of it, as --method smooth
    assert (
        final.selection["nested"]["class_search"]["full"]["entries"]
        == (alone.best.model_class.to_dict()["entries"])
    )
    assert final.model.structure_summary() == alone.model.structure_summary()
    np.testing.assert_array_equal(final.model.consequents, alone.model.consequents)
    assert final.model.provenance["n_samples"] == len(plan.train)
    assert final.model.provenance["nested"]["chosen"] == "class_search"


def test_bad_options_name_the_field():
    train = _flight(PARAMS, n=200)
    with pytest.raises(ValueError, match="nested must be a single hold-out split"):
        SmoothGA.build(train, nested=HoldoutSplit("folds"))
    with pytest.raises(ValueError, match="knots must be a StructureSearch"):
        SmoothGA.build(train, knots="2-5")
    assert NESTED_SPLIT.fraction == 0.2


def test_a_selection_part_is_predicted_only_so_it_may_be_smaller_than_the_model():
    from problems.quadrotor.fuzzy import FULL_ENTRIES
    from problems.quadrotor.physics import dataset_arrays
    from problems.quadrotor.scoring import SplitData
    from problems.quadrotor.solve import Regulariser

    arrays = dataset_arrays(_flight(PARAMS, n=200))
    kw = {"memberships": 2, "entries": FULL_ENTRIES, "family": "bspline4"}  # 288 consequents
    split = SplitData(*arrays, HoldoutSplit("blocks", fraction=0.25), Regulariser("smooth"), **kw)
    assert 3 * split.selection.regression.n_samples < split.full.regression.n_linear
    with pytest.raises(ValueError, match="fit part of the hold-out split .* is too small"):
        SplitData(*arrays, HoldoutSplit("blocks", fraction=0.5), Regulariser("smooth"), **kw)
