"""The evaluation subset of a long log: evenly spread in time, spanning the attitude range."""

import numpy as np
import pytest

from problems.quadrotor.scoring.sample_subset import evaluation_subset


def _log(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, n)) * 0.01  # irregular sampling
    q = np.column_stack([np.sin(3 * t), np.cos(2 * t), t]) + rng.normal(0, 0.01, (n, 3))
    return t, q


@pytest.mark.parametrize("size", [6, 50, 997])
def test_subset_is_small_sorted_spread_in_time_and_spans_the_range(size):
    t, q = _log(5000)
    idx = evaluation_subset(t, q, size)
    assert idx.dtype == np.int64 and idx.size <= size
    assert np.all(np.diff(idx) > 0) and idx[0] >= 0 and idx[-1] < t.size
    np.testing.assert_array_equal(q[idx].min(axis=0), q.min(axis=0))
    np.testing.assert_array_equal(q[idx].max(axis=0), q.max(axis=0))
    if size > 6:
        assert idx.size >= size - 6  # one sample per bucket, less the buckets of the extremes
        # no gap wider than three buckets (a bucket given up to an extreme, and its neighbours)
        assert np.diff(t[idx]).max() <= 3 * (t[-1] - t[0]) / size


def test_one_sample_per_bucket_nearest_its_centre():
    t, q = _log(3000, seed=1)
    size = 40
    idx = evaluation_subset(t, q, size)
    extremes = set(np.concatenate([q.argmin(axis=0), q.argmax(axis=0)]).tolist())
    width = (t[-1] - t[0]) / size
    expected = set(extremes)
    for k in range(size):  # brute force: the samples of bucket k, nearest its centre
        members = [i for i in range(t.size) if min(int((t[i] - t[0]) / width), size - 1) == k]
        if members and not extremes & set(members):
            centre = t[0] + (k + 0.5) * width
            expected.add(min(members, key=lambda i: abs(t[i] - centre)))
    assert set(idx.tolist()) == expected


def test_subset_of_a_short_log_is_the_log_and_bad_input_is_refused():
    t, q = _log(40)
    np.testing.assert_array_equal(evaluation_subset(t, q, 40), np.arange(40))
    np.testing.assert_array_equal(evaluation_subset(t, q, 1000), np.arange(40))
    with pytest.raises(ValueError, match="size must be an integer >= 6"):
        evaluation_subset(t, q, 5)
    with pytest.raises(ValueError, match="size must be an integer"):
        evaluation_subset(t, q, 10.0)
    with pytest.raises(ValueError, match="increasing"):
        evaluation_subset(t[::-1], q, 10)
    with pytest.raises(ValueError, match="shapes"):
        evaluation_subset(t, q[:, :2], 10)


def test_extremes_sharing_a_bucket_keep_the_subset_within_size():
    t = np.arange(1000) * 0.01
    q = np.zeros((1000, 3))
    q[500:506] = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]])
    idx = evaluation_subset(t, q, 20)
    assert idx.size <= 20
    assert set(range(500, 506)) <= set(idx.tolist())


def test_problem_scores_on_the_subset_and_refits_on_every_sample():
    """``QuadrotorProblem(evaluation_samples=n)``: the split data hold the subset's rows; the
    final model's consequents are those of the in-memory refit on all the samples (an
    independent path: ``refit_model`` on split data built from every sample)."""
    from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
    from problems.quadrotor.physics.model import QuadrotorParams
    from problems.quadrotor.problem import QuadrotorProblem
    from problems.quadrotor.scoring.generalising import (
        SplitData,
        evaluate_generalising,
        refit_model,
    )
    from problems.quadrotor.scoring.holdout import HoldoutSplit
    from problems.quadrotor.solve.regularisation import Regulariser

    df = simulate_dataset(
        "excitation", dt=0.02, duration=16.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    t, q, dq, ddq, tau = dataset_arrays(df)
    problem = QuadrotorProblem.generalising(df, evaluation_samples=300, memberships=3)
    rows = problem.evaluation_rows
    assert rows.shape == (300,) and problem.split_data.full.regression.n_samples == 300
    np.testing.assert_array_equal(
        problem.split_data.full.regression.ranges[:2],
        [[q[:, 0].min(), q[:, 0].max()], [q[:, 1].min(), q[:, 1].max()]],
    )
    genes = np.random.default_rng(0).integers(1, 65536, problem.layout.n_genes)
    ev = evaluate_generalising(genes, problem.split_data, refine=False)
    model = problem.refit(genes, ev.regularisation)
    assert model.provenance["n_samples"] == len(df)
    assert model.provenance["evaluation_samples"] == 300
    # the same chromosome and strength refitted in memory on split data of every sample (the
    # subset's normalisation ranges are the full log's, so the systems are the same)
    full = SplitData(t, q, dq, ddq, tau, HoldoutSplit(), Regulariser("smooth"), 3)
    reference = refit_model(genes, full, ev.regularisation)
    np.testing.assert_allclose(
        model.consequents,
        reference.consequents,
        rtol=1e-6,
        atol=1e-9 * np.abs(reference.consequents).max(),
    )
    with pytest.raises(ValueError, match="generalising scoring"):
        QuadrotorProblem.from_dataset(df, evaluation_samples=300)
