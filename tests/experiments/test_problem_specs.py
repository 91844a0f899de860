"""Problem specs: one object per problem, its options checked, instead of name checks."""

from __future__ import annotations

import math
import pickle

import pytest

from experiments._problems import (
    DEFAULT_CASE,
    BenchmarkSpec,
    PaperQuadrotorSpec,
    QuadrotorSpec,
    problem_spec,
)


def test_each_name_gets_its_kind_of_spec_and_specs_pickle():
    assert isinstance(problem_spec("quadrotor"), QuadrotorSpec)
    assert isinstance(problem_spec("quadrotor-paper"), PaperQuadrotorSpec)
    assert isinstance(problem_spec("dtlz2"), BenchmarkSpec)
    spec = problem_spec("quadrotor", case="unequal-wide")
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert spec.to_dict() == {"problem": "quadrotor", "problem_options": {"case": "unequal-wide"}}


def test_what_each_spec_measures():
    case = problem_spec("quadrotor")
    assert case.case_name == DEFAULT_CASE and case.has_test_window
    # the default sweep method (greybox-ga) has no local refinement; smooth-ga's has
    assert case.sweep_method == "greybox-ga" and not case.tunes_refinement
    assert problem_spec("quadrotor", method="smooth-ga").tunes_refinement
    assert "never used for tuning" in case.label
    data = QuadrotorSpec("quadrotor", {"data_path": "/x.parquet"})
    assert data.case_name is None and not data.has_test_window and "no test window" in data.label
    paper = problem_spec("quadrotor-paper")
    assert not paper.has_test_window and "training-fit benchmark" in paper.label
    assert paper.target == pytest.approx(math.log10(5e-7))
    zdt = problem_spec("zdt1")
    assert not zdt.tunes_refinement and zdt.target == 0.5 and zdt.label == ""


@pytest.mark.parametrize(
    ("name", "options", "needle"),
    [
        ("nope", {}, "problem must be one of"),
        (
            "quadrotor",
            {"dt": 0.01},
            "takes the options ['case', 'data_path', 'data_sha256', 'method']",
        ),
        ("quadrotor-paper", {"case": "paper-flat"}, "takes the options ['dt']"),
        ("quadrotor", {"case": "nowhere"}, "unknown identification case 'nowhere'"),
        ("quadrotor", {"case": "unequal-sines-angles"}, "is a flight log"),
    ],
)
def test_bad_specs_are_refused_with_what_is_expected(name, options, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        problem_spec(name, **options)


def test_the_paper_spec_builds_the_training_error_problem():
    problem = problem_spec("quadrotor-paper", dt=0.05).build({"refine": False})
    assert problem.objective_names[0] == "mse" and not problem.refine
    assert problem.t.shape == (61,)  # 3 s at 0.05 s
