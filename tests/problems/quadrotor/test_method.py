"""IdentificationMethod: one validated description of the scoring, its defaults and bounds."""

from __future__ import annotations

import dataclasses

import pytest

from problems.quadrotor.method import (
    DEFAULT_EVALUATION_SAMPLES,
    IdentificationMethod,
    MethodError,
)
from problems.quadrotor.physics import simulate_dataset
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring import HoldoutSplit, StructureSearch
from problems.quadrotor.solve import DEFAULT_LAMBDAS, Regulariser


def test_defaults_are_the_generalising_method():
    m = IdentificationMethod()
    assert m.scoring == "generalising"
    assert m.holdout == HoldoutSplit()
    assert m.regulariser == Regulariser("smooth", DEFAULT_LAMBDAS)
    assert m.structure is None and m.evaluation_samples == DEFAULT_EVALUATION_SAMPLES
    assert IdentificationMethod.from_options() == m
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.scoring = "paper"  # type: ignore[misc]
    with pytest.raises(TypeError):
        IdentificationMethod("paper")  # type: ignore[misc]  # keyword-only


def test_none_means_none_of_it():
    m = IdentificationMethod.from_options(holdout="none", evaluation_samples=0)
    assert m.holdout is None and m.evaluation_samples is None
    assert IdentificationMethod(holdout=None).holdout is None


@pytest.mark.parametrize(
    ("given", "field", "needle"),
    [
        ({"evaluation_samples": 5}, "evaluation_samples", ">= 6"),
        ({"evaluation_samples": True}, "evaluation_samples", "got True"),
        ({"holdout": "last:fraction=0.2"}, "holdout", "holdout"),
        ({"structure": "7-2"}, "structure", "7"),
        ({"lambdas": (1e-3, -1.0)}, "lambdas", "positive"),
        ({"regularisation": "lasso"}, "regularisation", "lasso"),
        ({"holdout": "none", "regularisation": "none"}, "holdout", "paper's method"),
        ({"folds": 3}, "folds", "unknown method option"),
    ],
)
def test_bad_options_name_their_field(given, field, needle):
    with pytest.raises(MethodError, match=needle) as info:
        IdentificationMethod.from_options("generalising", **given)
    assert info.value.field == field and info.value.fields == (field,)
    assert info.value.rule == ("paper-method" if "paper's" in needle else "value")


def test_generalising_options_given_to_the_paper_method_are_all_named():
    with pytest.raises(MethodError) as info:
        IdentificationMethod.from_options("paper", lambdas=(1e-3,), structure="2-5")
    assert info.value.rule == "generalising-only"
    assert info.value.fields == ("lambdas", "structure") and info.value.field == "lambdas"
    with pytest.raises(MethodError) as info:
        IdentificationMethod(scoring="paper", regulariser=Regulariser("none"), holdout=None)
    assert info.value.rule == "generalising-only" and info.value.fields == ("evaluation_samples",)


def test_a_toml_table_gives_the_method_with_its_own_defaults():
    table = {"holdout": {"kind": "final", "fraction": 0.2}, "lambdas": [1e-4, 1e-3]}
    m = IdentificationMethod.from_dict(table)
    assert m.scoring == "generalising" and m.holdout == HoldoutSplit(kind="final", fraction=0.2)
    assert m.regulariser == Regulariser("smooth", (1e-4, 1e-3))
    assert m.evaluation_samples == DEFAULT_EVALUATION_SAMPLES
    assert IdentificationMethod.from_dict({"method": "paper"}) == IdentificationMethod.paper()
    assert IdentificationMethod.from_dict({}) == IdentificationMethod()


@pytest.mark.parametrize(
    ("table", "field", "needle"),
    [
        ({"holdout": {"kind": "last"}}, "holdout", "holdout table: holdout kind must be one of"),
        ({"holdout": {"blockz": 3}}, "holdout", "holdout table: "),
        ({"lambdas": "1e-3"}, "lambdas", "lambdas must be a list of positive numbers"),
        ({"lambdas": [1e-3, 0.0]}, "lambdas", "positive"),
        ({"method": "smoothest"}, "method", "method must be one of"),
        ({"method": "paper", "structure": "2-5"}, "structure", "only with the generalising"),
        ([1, 2], "method", "must be a table"),
    ],
)
def test_a_bad_toml_table_names_the_field(table, field, needle):
    with pytest.raises(MethodError, match=needle) as info:
        IdentificationMethod.from_dict(table)
    assert info.value.field == field


def test_the_paper_method_takes_no_generalising_option():
    paper = IdentificationMethod.paper()
    assert paper.holdout is None and not paper.regulariser.active
    assert paper.evaluation_samples is None and paper.structure is None
    assert IdentificationMethod.from_options("paper") == paper
    with pytest.raises(MethodError, match="structure: only with the generalising method"):
        IdentificationMethod.from_options("paper", structure="2-5")
    with pytest.raises(MethodError, match="holdout: only with the generalising method"):
        IdentificationMethod(
            scoring="paper", evaluation_samples=None, regulariser=Regulariser("none")
        )


@pytest.mark.parametrize(
    "method",
    [
        IdentificationMethod(),
        IdentificationMethod.paper(),
        IdentificationMethod(
            holdout=HoldoutSplit(kind="final", fraction=0.2),
            regulariser=Regulariser("ridge", (1e-4,)),
            structure=StructureSearch(2, 6),
            evaluation_samples=None,
        ),
    ],
)
def test_dict_round_trip(method):
    assert IdentificationMethod.from_dict(method.to_dict()) == method


def test_the_problem_gets_the_method_options():
    flight = simulate_dataset("paper", dt=0.01)
    method = IdentificationMethod(holdout=HoldoutSplit(blocks=4), evaluation_samples=200)
    problem = QuadrotorProblem.for_method(flight, method, refine=False)
    assert problem.holdout == method.holdout and problem.regulariser == method.regulariser
    assert problem.evaluation_samples == 200 and len(problem.evaluation_rows) == 200
    assert not QuadrotorProblem.for_method(flight, IdentificationMethod.paper()).generalising_scores
    with pytest.raises(ValueError, match="holdout: given by the method"):
        QuadrotorProblem.for_method(flight, method, holdout=None)
    with pytest.raises(ValueError, match="evaluation_samples must be an integer >= 6"):
        QuadrotorProblem.from_dataset(flight, holdout=HoldoutSplit(), evaluation_samples=3)
