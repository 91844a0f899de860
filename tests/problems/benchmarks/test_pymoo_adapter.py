"""Tests for problems.benchmarks.pymoo_adapter: decoding, constraint violation, engine runs.

The violation is checked against pymoo's own constraint violation (its Evaluator's ``CV``) and
against hand-written formulas; pymoo is in the test environment (the ``bench`` extra).
"""

import builtins
import pickle

import numpy as np
import pytest

import evo
from evo.config import Termination, preset
from problems.benchmarks.pymoo_adapter import PYMOO_INSTALL_HINT, PymooProblem, pymoo_problem

pymoo_problem_module = pytest.importorskip("pymoo.core.problem")
from pymoo.core.evaluator import Evaluator  # noqa: E402
from pymoo.core.population import Population  # noqa: E402


class Equality(pymoo_problem_module.Problem):
    """min (x0, x1) on [-1, 2]^2 subject to x0 + x1 = 1 and x0 <= 0.5 (hand-checkable)."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, n_eq_constr=1, xl=-1.0, xu=2.0)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = np.column_stack([x[:, 0], x[:, 1]])
        out["G"] = (x[:, 0] - 0.5)[:, None]
        out["H"] = (x[:, 0] + x[:, 1] - 1.0)[:, None]


def pymoo_cv(problem, x):
    pop = Evaluator().eval(problem, Population.new(X=x))
    return pop.get("CV")[:, 0]


def test_genes_decode_linearly_onto_the_bounds():
    p = pymoo_problem("osy", bits=4)
    top = p.layout.max_value
    genes = np.array([[0] * 6, [top] * 6, [5] * 6])
    x = p.decode(genes)
    np.testing.assert_allclose(x[0], [0, 0, 1, 0, 1, 0])
    np.testing.assert_allclose(x[1], [10, 10, 5, 6, 5, 10])
    np.testing.assert_allclose(x[2], p.xl + (p.xu - p.xl) * 5 / 15)


@pytest.mark.parametrize("name", ["osy", "bnh", "tnk", "c2dtlz2", "c3dtlz4"])
def test_objectives_and_violation_equal_pymoos_own(name):
    p = pymoo_problem(name)
    rng = np.random.default_rng(1)
    genes = rng.integers(0, p.layout.max_value + 1, size=(64, p.layout.n_genes))
    result = p.evaluate(genes)
    x = p.decode(genes)
    np.testing.assert_allclose(result.objectives, p.problem.evaluate(x, return_values_of=["F"]))
    np.testing.assert_allclose(result.violation, pymoo_cv(p.problem, x), rtol=1e-12, atol=0)
    assert (result.violation > 0).any()
    if name in ("bnh", "tnk"):  # random points are feasible there too
        assert (result.violation == 0).any()


def test_equality_constraints_count_beyond_the_tolerance():
    p = PymooProblem(Equality(), bits=8)
    x = np.array([[0.25, 0.75], [0.25, 0.75 + 5e-5], [0.25, 0.9], [1.0, 0.0], [1.5, 1.0]])
    _, violation = p.evaluate_x(x)
    # |H| - 1e-4 beyond the tolerance, plus max(0, x0 - 0.5)
    np.testing.assert_allclose(violation, [0.0, 0.0, 0.15 - 1e-4, 0.5, 1.0 + 1.5 - 1e-4])
    np.testing.assert_allclose(violation, pymoo_cv(p.problem, x), atol=1e-15)
    _, loose = PymooProblem(Equality(), eq_tolerance=0.2).evaluate_x(x)
    np.testing.assert_allclose(loose, [0.0, 0.0, 0.0, 0.5, 1.0 + 1.3])


def test_unconstrained_problem_reports_no_violation_and_pickles():
    p = pymoo_problem("zdt1", n_var=5)
    genes = np.random.default_rng(0).integers(0, p.layout.max_value + 1, size=(3, 5))
    assert p.evaluate(genes).violation is None
    clone = pickle.loads(pickle.dumps(p))
    np.testing.assert_array_equal(clone.evaluate(genes).objectives, p.evaluate(genes).objectives)


def test_engine_on_a_constrained_pymoo_problem_ends_feasible_and_is_reproducible():
    p = pymoo_problem("bnh")
    config = preset("nsga2").replace(island_size=20)
    runs = [
        evo.run(problem=p, config=config, termination=Termination(generations=15), seed=3)
        for _ in range(2)
    ]
    assert runs[0].population_digest() == runs[1].population_digest()
    front_x = p.decode(runs[0].front_genes)
    assert len(front_x) > 5
    np.testing.assert_array_equal(pymoo_cv(p.problem, front_x), 0.0)


def test_bad_inputs_name_the_field():
    with pytest.raises(ValueError, match="bits must be an integer in \\[1, 62\\]; got 0"):
        pymoo_problem("zdt1", bits=0)
    with pytest.raises(ValueError, match="eq_tolerance must be a finite float >= 0; got -1"):
        PymooProblem(Equality(), eq_tolerance=-1)
    with pytest.raises(TypeError, match="has no 'n_var'"):
        PymooProblem(object())
    unbounded = Equality()
    unbounded.xu = np.array([np.inf, 1.0])
    with pytest.raises(ValueError, match="xu must be 2 finite bounds"):
        PymooProblem(unbounded)
    swapped = Equality()
    swapped.xl = np.array([3.0, -1.0])
    with pytest.raises(ValueError, match="xl\\[0\\] = 3.0 exceeds xu\\[0\\] = 2.0"):
        PymooProblem(swapped)
    with pytest.raises(ValueError, match="pymoo problem 'no-such-problem'"):
        pymoo_problem("no-such-problem")
    with pytest.raises(ValueError, match="genes must have shape \\(batch_size, 2\\)"):
        PymooProblem(Equality()).evaluate(np.zeros((2, 3), dtype=np.int64))


def test_missing_pymoo_gives_the_install_hint(monkeypatch):
    real_import = builtins.__import__

    def no_pymoo(name, *args, **kwargs):
        if name.startswith("pymoo"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pymoo)
    import sys

    for module in [m for m in sys.modules if m.startswith("pymoo")]:
        monkeypatch.delitem(sys.modules, module)
    with pytest.raises(ImportError, match="fuzzygenetic\\[bench\\]") as info:
        pymoo_problem("zdt1")
    assert PYMOO_INSTALL_HINT in str(info.value)


def test_the_readme_pymoo_script_runs_and_ends_feasible():
    from pathlib import Path

    readme = (Path(__file__).parents[3] / "README.md").read_text()
    start = readme.index("from problems.benchmarks.pymoo_adapter import pymoo_problem")
    block = readme[
        readme.rindex("```python", 0, start) + len("```python") : readme.index("```", start)
    ]
    assert len([line for line in block.splitlines() if line.strip()]) == 5
    namespace: dict = {}
    exec(block.replace("10_000", "1_000").replace("print(", "len("), namespace)  # noqa: S102
    front = namespace["result"].front_genes
    x = namespace["problem"].decode(front)
    assert len(x) > 3
    np.testing.assert_array_equal(pymoo_cv(namespace["problem"].problem, x), 0.0)
