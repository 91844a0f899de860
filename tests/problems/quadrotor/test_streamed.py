"""Least squares over a log in chunks: the same solution as the whole matrix, in less memory."""

import numpy as np
import pytest

from problems.quadrotor.fuzzy.partitions import breakpoints
from problems.quadrotor.fuzzy.regression import stack_torques
from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.physics.model import QuadrotorParams
from problems.quadrotor.scoring.generalising import SplitData, refit_model
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.scoring.sample_subset import evaluation_subset
from problems.quadrotor.scoring.streamed import StreamedQR, chunk_systems, streamed_refit
from problems.quadrotor.solve.regularisation import Regulariser, augmented_weight

K = 3


@pytest.fixture(scope="module")
def flight():
    df = simulate_dataset(
        "excitation", dt=0.05, duration=12.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    return dataset_arrays(df)


@pytest.mark.parametrize("chunks", [[200], [3, 50, 7, 140], [60, 60, 60, 20]])
def test_streamed_qr_solves_the_stacked_system(chunks):
    rng = np.random.default_rng(0)
    A = rng.normal(size=(200, 8)) * np.logspace(0, 3, 8)
    y = rng.normal(size=200)
    W = rng.normal(size=(3, 8))
    acc = StreamedQR(8)
    edges = np.cumsum([0, *chunks])
    for i, j in zip(edges[:-1], edges[1:], strict=True):
        acc.add(A[i:j], y[i:j])
    assert acc.n_rows == 200
    assert acc.sum_squares == pytest.approx(float(np.sum(A**2)))
    # R^T R = A^T A, whatever the chunks
    np.testing.assert_allclose(acc.R.T @ acc.R, A.T @ A, rtol=1e-10, atol=1e-8)
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    sol = acc.solve()
    np.testing.assert_allclose(sol.c, c, rtol=1e-9, atol=1e-12)
    r = y - A @ c
    assert acc.residual_ss + sol.cost == pytest.approx(float(r @ r), rel=1e-9)
    Aa, ya = np.vstack([A, W]), np.concatenate([y, np.zeros(3)])
    np.testing.assert_allclose(acc.solve(W).c, np.linalg.lstsq(Aa, ya, rcond=None)[0], rtol=1e-9)


def test_streamed_qr_rcond_truncates_a_rank_deficient_system_as_the_full_one():
    # A = U diag(s) V^T with one singular value 1e-13 of the largest: below the full system's
    # default cutoff eps * max(M, P) = 4.4e-12 (M = 20,000 rows), above eps * P = 1.3e-15 of the
    # reduced P x P system, so only the full system's default drops it
    rng = np.random.default_rng(7)
    m, p = 20_000, 6
    U = np.linalg.qr(rng.normal(size=(m, p)))[0]
    V = np.linalg.qr(rng.normal(size=(p, p)))[0]
    s = np.array([1.0, 0.5, 0.3, 0.2, 0.1, 1e-13])
    A = (U * s) @ V.T
    y = rng.normal(size=m)
    acc = StreamedQR(p)
    for i in range(0, m, 7_000):
        acc.add(A[i : i + 7_000], y[i : i + 7_000])

    def truncated(rank):
        """The minimum-norm solution keeping the ``rank`` largest singular values."""
        return V[:, :rank] @ ((U[:, :rank].T @ y) / s[:rank])

    sol = acc.solve()
    assert sol.rank == p - 1 == np.linalg.matrix_rank(A)  # numpy's default is the same cutoff
    np.testing.assert_allclose(sol.c, truncated(p - 1), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(sol.c, np.linalg.lstsq(A, y, rcond=None)[0], rtol=1e-8, atol=1e-10)
    given = acc.solve(rcond=0.25)  # keeps 1, 0.5 and 0.3
    assert given.rank == 3
    np.testing.assert_allclose(given.c, truncated(3), rtol=1e-8, atol=1e-10)
    assert acc.solve(rcond=1e-15).rank == p  # a cutoff below 1e-13 keeps the small one


def test_streamed_qr_refuses_bad_rows_and_too_few_of_them():
    acc = StreamedQR(4)
    acc.add(np.ones((2, 4)), np.ones(2))
    with pytest.raises(ValueError, match="fewer rows than columns"):
        acc.solve()
    with pytest.raises(ValueError, match=r"A must be \(m, 4\)"):
        acc.add(np.ones((2, 3)), np.ones(2))
    with pytest.raises(ValueError, match="finite"):
        acc.add(np.full((2, 4), np.nan), np.ones(2))


def test_chunks_stack_to_the_whole_regression_matrix(flight):
    t, q, dq, ddq, tau = flight
    data = SplitData(t, q, dq, ddq, tau, None, Regulariser(), K)
    reg = data.full.regression
    bs = list(breakpoints(np.random.default_rng(1).uniform(0.1, 1, (6, K - 1))))
    parts = list(chunk_systems(reg, q, dq, ddq, tau, bs, chunk=70))
    assert len(parts) == -(-t.size // 70)
    A = reg.matrix(bs)
    n = t.size
    rows = np.concatenate(  # chunk i's rows are component-major within the chunk
        [np.concatenate([k * n + np.arange(i, min(n, i + 70)) for k in range(3)])
         for i in range(0, n, 70)]
    )  # fmt: skip
    np.testing.assert_array_equal(np.vstack([a for a, _ in parts]), A[rows])
    np.testing.assert_array_equal(np.concatenate([y for _, y in parts]), stack_torques(tau)[rows])
    with pytest.raises(ValueError, match="chunk must be a positive integer"):
        next(chunk_systems(reg, q, dq, ddq, tau, bs, chunk=0))


@pytest.mark.parametrize("lam", [0.0, 1e-3])
def test_streamed_refit_is_the_refit_on_every_sample(flight, lam):
    """The GA's data is a subset; the model's consequents are fitted on the whole log."""
    t, q, dq, ddq, tau = flight
    idx = evaluation_subset(t, q, 100)
    subset = SplitData(
        t[idx], q[idx], dq[idx], ddq[idx], tau[idx], HoldoutSplit(), Regulariser(), K
    )
    whole = SplitData(t, q, dq, ddq, tau, HoldoutSplit(), Regulariser(), K)
    np.testing.assert_array_equal(subset.full.regression.ranges, whole.full.regression.ranges)
    genes = np.random.default_rng(2).integers(1, 65536, whole.n_genes)
    model = streamed_refit(genes, subset, lam, q, dq, ddq, tau, {"note": "x"}, chunk=90)
    # brute force on the whole log
    bs = list(breakpoints(genes.reshape(-1, K - 1).astype(float)))
    A, y = whole.full.matrix(bs), whole.full.y
    W = augmented_weight(A, lam) * whole.L if lam > 0 else whole.L[:0]
    c = np.linalg.lstsq(np.vstack([A, W]), np.concatenate([y, np.zeros(len(W))]), rcond=None)[0]
    np.testing.assert_allclose(model.consequents, c, rtol=1e-6, atol=1e-8 * np.abs(c).max())
    np.testing.assert_allclose(
        model.consequents, refit_model(genes, whole, lam).consequents, rtol=1e-6, atol=1e-8
    )
    assert model.provenance["n_samples"] == t.size and model.provenance["note"] == "x"
    with pytest.raises(ValueError, match="all-zero"):
        streamed_refit(np.zeros(whole.n_genes, dtype=int), subset, lam, q, dq, ddq, tau)
    with pytest.raises(ValueError, match=r"must all be \(N, 3\)"):
        streamed_refit(genes, subset, lam, q, dq[:-1], ddq, tau)
