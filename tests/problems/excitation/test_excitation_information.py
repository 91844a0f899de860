"""Information criteria against NumPy computations on brute-force-built matrices."""

from __future__ import annotations

import numpy as np

from problems.excitation.information import (
    MAX_LOG10_COND,
    information,
    reference_matrix,
    reference_penalty,
)
from problems.quadrotor.physics import excitation_trajectory, sample_times


def test_d_criterion_and_condition_match_numpy_on_a_random_system():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(60, 8)) * np.logspace(0, 2, 8)
    L = np.diff(np.eye(8), axis=0)
    lam = 1e-3
    info = information(A, L, lam)
    s = np.sum(A**2) / A.size
    sign, logdet = np.linalg.slogdet(A.T @ A / 60 + lam * s * L.T @ L)
    assert sign == 1
    np.testing.assert_allclose(info.d_criterion, -logdet / 8, rtol=1e-12)
    np.testing.assert_allclose(info.log10_cond, np.log10(np.linalg.cond(A)), rtol=1e-12)
    assert info.rank == 8 and info.full_rank


def test_a_repeated_column_is_rank_deficient_singular_and_still_has_a_d_criterion():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(30, 5))
    A[:, 4] = A[:, 1]
    L = np.diff(np.eye(5), axis=0)  # the difference of columns 1 and 4 is not in its null space
    info = information(A, L, 1e-2)
    assert info.rank == np.linalg.matrix_rank(A) == 4 and not info.full_rank
    assert info.log10_cond == MAX_LOG10_COND
    s = np.sum(A**2) / A.size
    _, logdet = np.linalg.slogdet(A.T @ A / 30 + 1e-2 * s * L.T @ L)
    np.testing.assert_allclose(info.d_criterion, -logdet / 5, rtol=1e-10)


def test_reference_structure_on_the_default_sines():
    t = sample_times(10.0, 0.1)
    q, dq, ddq = excitation_trajectory().angles(t)
    A = reference_matrix(q, dq, ddq)
    assert A.shape == (3 * t.size, 172)
    # a box wider than the data leaves the outer rules with less data: worse conditioned
    box = np.array([[-1.0, 1.0], [-1.0, 1.0], [-2.0, 2.0]])
    wide = reference_matrix(q, dq, ddq, ranges=box)
    L = reference_penalty()
    assert information(wide, L).log10_cond > information(A, L).log10_cond
