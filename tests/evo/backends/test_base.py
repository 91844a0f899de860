"""Batch splitting and reassembly, the building blocks that make every backend equal serial."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from toy_problems import ToyProblem, toy_genes

from evo.backends.base import (
    check_genes,
    evaluate_safely,
    merge_batches,
    pinned_blas_threads,
    split_batches,
)
from evo.problem import EvaluationResult


@given(st.integers(0, 500), st.integers(1, 64))
def test_split_batches_is_an_ordered_near_equal_partition(n, k):
    slices = split_batches(n, k)
    covered = [i for s in slices for i in range(n)[s]]
    assert covered == list(range(n))  # contiguous, in order, no overlap, no gap
    assert len(slices) == min(k, n)
    sizes = [s.stop - s.start for s in slices]
    assert not sizes or max(sizes) - min(sizes) <= 1


@given(st.integers(1, 40), st.integers(1, 9), st.integers(0, 2**31 - 1))
def test_split_evaluate_merge_equals_one_batch(n, k, seed):
    genes = toy_genes(n, seed=seed)
    rng = np.random.default_rng(seed)
    bad = int(genes[rng.integers(n), 0])  # at least one genome raises
    problem = ToyProblem(raise_on_first_gene=bad)
    whole = evaluate_safely(problem, genes)
    slices = split_batches(n, k)
    merged = merge_batches([evaluate_safely(problem, genes[s]) for s in slices], genes, slices)
    np.testing.assert_array_equal(merged.objectives, whole.objectives)
    np.testing.assert_array_equal(merged.failed, whole.failed)
    assert merged.reasons == whole.reasons
    if whole.genes is None:
        assert merged.genes is None
    else:
        np.testing.assert_array_equal(merged.genes, whole.genes)


def test_merge_fills_genes_of_an_all_failed_batch_with_its_input():
    genes = np.arange(8, dtype=np.int64).reshape(4, 2)
    ok = EvaluationResult(np.zeros((2, 1)), genes=genes[:2] + 100)
    failed = EvaluationResult(np.full((2, 1), np.nan), failed=np.ones(2, bool), reasons=["x", "y"])
    merged = merge_batches([ok, failed], genes, [slice(0, 2), slice(2, 4)])
    np.testing.assert_array_equal(merged.genes, np.vstack([genes[:2] + 100, genes[2:]]))
    assert merged.reasons == ["", "", "x", "y"]
    with pytest.raises(ValueError, match="got 1 batch results for 2 batches"):
        merge_batches([ok], genes, [slice(0, 2), slice(2, 4)])


def test_pinned_blas_threads_sets_and_restores_thread_variables(monkeypatch):
    import os

    from threadpoolctl import threadpool_info

    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with pinned_blas_threads():
        assert os.environ["OMP_NUM_THREADS"] == os.environ["OPENBLAS_NUM_THREADS"] == "1"
        assert {pool["num_threads"] for pool in threadpool_info()} == {1}
    assert os.environ["OMP_NUM_THREADS"] == "7"
    assert "OPENBLAS_NUM_THREADS" not in os.environ


@pytest.mark.parametrize(
    "bad",
    [np.zeros(3, dtype=np.int64), np.zeros((2, 2)), [[0.5, 1.0]]],
    ids=["1d", "float", "list"],
)
def test_check_genes_names_shape_and_dtype(bad):
    with pytest.raises(
        ValueError, match=r"serial backend: expected genes with shape \(batch_size, n_genes\)"
    ):
        check_genes(bad, "serial")


def test_failure_reason_names_the_exception_once_with_where_it_was_raised():
    from evo.backends.base import evaluate_safely

    class Raises(ToyProblem):
        def evaluate(self, genes):
            raise ValueError(f"bad gene {int(genes[0, 0])}")

    genes = toy_genes(2, seed=1)
    result = evaluate_safely(Raises(), genes)
    reason = result.reasons[0]
    assert reason.count("bad gene") == 1
    assert (
        f"genome {genes[0].tolist()}" in reason and "raised in evaluate at test_base.py:" in reason
    )


def test_failure_flags_of_the_wrong_length_are_a_contract_error():
    from evo.problem import EvaluationResult, check_result

    class Short(ToyProblem):
        def evaluate(self, genes):
            r = super().evaluate(genes)
            return EvaluationResult(r.objectives, r.genes, failed=[True])

    genes = toy_genes(3, seed=2)
    with pytest.raises(ValueError, match="1 failure flags and 3 reasons for 3 genomes"):
        check_result(Short().evaluate(genes), 3, Short())
