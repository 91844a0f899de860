"""Constraint handling: Deb's feasibility rules, checked against brute force and hand-made sets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import evo
from evo.cache import EvaluationCache
from evo.constraints import feasibility_first_ranks
from evo.history import island_rows, population_front
from evo.problem import EvaluationResult, GenomeLayout, check_result
from evo.ranking import rank


def _dominates(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a <= b) and np.any(a < b))


def _constraint_dominates(fa, va, fb, vb) -> bool:
    """Deb (2000): feasible beats infeasible; smaller violation wins; else Pareto dominance."""
    if va == 0 and vb == 0:
        return _dominates(fa, fb)
    if va == 0:
        return True
    if vb == 0:
        return False
    return va < vb


def _brute_force_fronts(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Front index (1-based) by peeling under constraint domination, all pairs compared."""
    n = f.shape[0]
    front = np.zeros(n, dtype=int)
    left = set(range(n))
    k = 0
    while left:
        k += 1
        current = [
            i
            for i in left
            if not any(_constraint_dominates(f[j], v[j], f[i], v[i]) for j in left if j != i)
        ]
        for i in current:
            front[i] = k
            left.discard(i)
    return front


def _slice(f: np.ndarray) -> np.ndarray:
    return rank(f, "slice")


def test_a_hand_made_set_is_ordered_by_the_three_rules():
    f = np.array([[3.0, 3.0], [1.0, 1.0], [2.0, 0.5], [0.0, 0.0], [5.0, 5.0], [0.1, 0.1]])
    v = np.array([0.0, 0.0, 0.0, 2.0, 0.5, 2.0])
    r = feasibility_first_ranks(f, v, _slice)
    # feasible: rows 1 and 2 are non-dominated (position 1), row 0 next (position 3); then the
    # infeasible by violation: row 4 (0.5), rows 3 and 5 tied (2.0), whatever their objectives
    np.testing.assert_array_equal(r, [3.0, 1.0, 1.0, 5.0, 4.0, 5.0])


def test_without_positive_violation_the_ranks_are_the_unconstrained_ones():
    f = np.random.default_rng(0).random((9, 3))
    expected = rank(f, "block")
    for v in (None, np.zeros(9)):
        np.testing.assert_array_equal(
            feasibility_first_ranks(f, v, lambda x: rank(x, "block")), expected
        )


def test_infeasible_individuals_do_not_change_the_order_of_the_feasible_ones():
    rng = np.random.default_rng(1)
    f = rng.random((12, 2))
    v = np.where(rng.random(12) < 0.5, 0.0, rng.random(12))
    v[0] = 0.0
    r = feasibility_first_ranks(f, v, lambda x: rank(x, "block"))
    feasible = v == 0
    alone = rank(f[feasible], "block")
    for i, j in itertools.combinations(range(int(feasible.sum())), 2):
        assert np.sign(r[feasible][i] - r[feasible][j]) == np.sign(alone[i] - alone[j])


@pytest.mark.parametrize("seed", range(5))
def test_order_agrees_with_brute_force_constrained_non_dominated_sorting(seed):
    rng = np.random.default_rng(seed)
    n = 15
    f = rng.integers(0, 4, size=(n, 2)).astype(float)  # many ties and duplicates
    v = np.where(rng.random(n) < 0.4, 0.0, rng.integers(1, 4, size=n).astype(float))
    r = feasibility_first_ranks(f, v, _slice)
    fronts = _brute_force_fronts(f, v)
    for i, j in itertools.combinations(range(n), 2):
        assert np.sign(r[i] - r[j]) == np.sign(fronts[i] - fronts[j]), (i, j)


def test_failed_rows_rank_after_every_infeasible_one():
    f = np.array([[1.0, 1.0], [np.nan, np.nan], [0.0, 0.0], [2.0, 2.0]])
    v = np.array([0.0, 0.0, 3.0, np.nan])
    r = feasibility_first_ranks(f, v, _slice)
    np.testing.assert_array_equal(r[[0, 2]], [1.0, 2.0])
    assert np.isnan(r[1]) and np.isnan(r[3])


class _Problem:
    objective_names = ("a",)
    layout = GenomeLayout(1, 3)

    def __init__(self, violation):
        self.violation = violation

    def evaluate(self, genes):
        return EvaluationResult(genes.astype(float), violation=self.violation)


def test_check_result_refuses_negative_or_misshaped_violations():
    genes = np.zeros((2, 1), dtype=np.int64)
    with pytest.raises(ValueError, match=r"violation -0.5 for genome 1; violations are >= 0"):
        check_result(_Problem([0.0, -0.5]).evaluate(genes), 2, _Problem(None))
    with pytest.raises(ValueError, match=r"violations of shape \(3,\); expected \(2,\)"):
        check_result(_Problem([0.0, 0.0, 1.0]).evaluate(genes), 2, _Problem(None))


def test_concatenate_fills_batches_without_violations_with_feasible_zeros():
    a = EvaluationResult(np.ones((2, 1)), violation=[0.0, 4.0])
    b = EvaluationResult(np.ones((1, 1)))
    np.testing.assert_array_equal(EvaluationResult.concatenate([a, b]).violation, [0, 4, 0])
    assert EvaluationResult.concatenate([b, b]).violation is None


def test_cache_round_trips_violations_and_reads_old_arrays_as_feasible():
    cache = EvaluationCache(8, 1, 1)
    keys = cache.keys(np.eye(3, 8, dtype=np.uint8))
    cache.store(keys, np.zeros((3, 1)), None, np.array([0.0, 1.5, np.inf]))
    arrays = cache.to_arrays()
    back = EvaluationCache.from_arrays(arrays, 8, 1, 1)
    np.testing.assert_array_equal(back.lookup_violations(keys[::-1]), [np.inf, 1.5, 0.0])
    del arrays["cache_violations"]
    old = EvaluationCache.from_arrays(arrays, 8, 1, 1)
    np.testing.assert_array_equal(old.lookup_violations(keys), [0.0, 0.0, 0.0])


def test_history_and_front_count_only_feasible_individuals():
    obj = np.array([[[0.0, 0.0], [1.0, 2.0], [2.0, 1.0], [np.nan, np.nan]]])
    v = np.array([[5.0, 0.0, 0.0, 0.0]])
    (row,) = island_rows(0, obj, ("x", "y"), 4, 0, 0.1, violations=v)
    assert (row["n_failed"], row["n_infeasible"], row["n_nondominated"]) == (1, 1, 2)
    assert (row["best_x"], row["best_y"]) == (1.0, 1.0)
    genes = np.arange(4).reshape(1, 4, 1)
    front_genes, _ = population_front(genes, obj, v)
    np.testing.assert_array_equal(front_genes.ravel(), [1, 2])


class Threshold:
    """min (x, 1 - x) over x in [0, 1], subject to x >= 0.75 (violation 0.75 - x)."""

    objective_names = ("x", "one_minus_x")
    layout = GenomeLayout(1, 8)

    def __init__(self, constrained: bool = True) -> None:
        self.constrained = constrained

    def evaluate(self, genes):
        x = genes[:, 0] / 255.0
        v = np.maximum(0.0, 0.75 - x) if self.constrained else None
        return EvaluationResult(np.column_stack([x, 1 - x]), violation=v)


@pytest.mark.parametrize("preset", ["nsga2", "nemes2016", "general-constrained"])
def test_a_run_ends_with_a_feasible_front_on_the_constrained_side(preset):
    result = evo.run(
        problem=Threshold(),
        config=evo.preset(preset),
        termination=evo.Termination(generations=15),
        seed=3,
    )
    x = result.front_objectives[:, 0]
    assert x.size and np.all(x >= 0.75)
    # without the constraint the same run reaches below 0.75: the constraint did the work
    free = evo.run(
        problem=Threshold(False),
        config=evo.preset(preset),
        termination=evo.Termination(generations=15),
        seed=3,
    )
    assert free.front_objectives[:, 0].min() < 0.75
    assert result.violations.shape == result.objectives.shape[:2]
    assert "n_infeasible" in result.history


def test_all_zero_violations_give_the_unconstrained_run_bit_for_bit():
    class Zeros(Threshold):
        def evaluate(self, genes):
            out = super().evaluate(genes)
            out.violation = np.zeros(len(out))
            return out

    kw = dict(config=evo.preset("nsga2"), termination=evo.Termination(generations=6), seed=2)
    a = evo.run(problem=Threshold(False), **kw)
    b = evo.run(problem=Zeros(False), **kw)
    assert a.population_digest() == b.population_digest()


def test_resume_with_violations_equals_an_uninterrupted_run(tmp_path):
    kw = dict(problem=Threshold(), config=evo.preset("nsga2"), seed=4)
    full = evo.run(termination=evo.Termination(generations=8), **kw)
    evo.run(termination=evo.Termination(generations=4), checkpoint_dir=tmp_path, **kw)
    resumed = evo.run(
        termination=evo.Termination(generations=8), checkpoint_dir=tmp_path, resume=True, **kw
    )
    assert resumed.population_digest() == full.population_digest()
    np.testing.assert_array_equal(resumed.violations, full.violations)
