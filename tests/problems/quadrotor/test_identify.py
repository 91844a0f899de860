"""The public interface problems.quadrotor.identify re-exports its modules' names unchanged."""

import importlib

import pytest

import problems.quadrotor.identify as identify

HOMES = {
    "solve.training": ["TrainingData"],
    "fuzzy.genes": ["GENE_BITS", "GENE_MAX", "decode_genes", "encode_groups", "uniform_genes"],
    "solve.linear": ["LinearSolution", "solve_linear", "projected_jacobian"],
    "solve.projection": ["Projection"],
    "scoring.evaluation": [
        "LOG10_COND_SINGULAR",
        "WORST_OBJECTIVES",
        "OBJECTIVE_NAMES",
        "ChromosomeEvaluation",
        "evaluate_chromosome",
    ],
    "fuzzy.fuzzy_model": ["FuzzyInertiaModel", "fit_model", "load_model"],
}


@pytest.mark.parametrize("module", sorted(HOMES))
def test_identify_re_exports_each_home_module(module):
    home = importlib.import_module(f"problems.quadrotor.{module}")
    for name in HOMES[module]:
        assert name in home.__all__
        assert getattr(identify, name) is getattr(home, name), name


def test_identify_exports_exactly_the_home_names():
    assert sorted(identify.__all__) == sorted(n for names in HOMES.values() for n in names)
