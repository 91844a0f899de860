"""Shared data for the quadrotor identification tests: a well-excited training set and the paper's."""

import numpy as np
import pytest
from quadrotor_motions import UNEQUAL, sum_of_sines_motion
from threadpoolctl import threadpool_limits

from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.solve.training import TrainingData

#: the paper's non-dominated check chromosome (project note, section 3) and its breakpoints
PAPER_GENES = (
    61029, 8550, 10175, 18348, 6668, 22470, 11993, 57404, 608, 18024, 25310, 39946,
    26698, 53573, 39807, 47476, 1909, 46, 52007, 47288, 3712, 920, 50956, 5174,
)  # fmt: skip
PAPER_B = (
    (0.6221, 0.7093, 0.8130),
    (0.0677, 0.2957, 0.4174),
    (0.0072, 0.2221, 0.5238),
    (0.1593, 0.4791, 0.7167),
    (0.0189, 0.0193, 0.5330),
    (0.0611, 0.0762, 0.9148),
)


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """Single-threaded BLAS, as in the evaluation backends (and faster on a shared machine)."""
    with threadpool_limits(1):
        yield


@pytest.fixture
def sum_of_sines():
    """:func:`sum_of_sines_motion`: ``(q, dq, ddq, tau)`` for ``(n, seed, params)``."""
    return sum_of_sines_motion


@pytest.fixture(scope="module")
def paper_chromosome():
    """``(genes (24,), breakpoints (6, 3))`` of the paper's check chromosome."""
    return np.array(PAPER_GENES), np.array(PAPER_B)


@pytest.fixture(scope="module")
def unequal():
    return UNEQUAL


@pytest.fixture(scope="module")
def excited():
    return TrainingData(*sum_of_sines_motion(), source="test:excited")


@pytest.fixture(scope="module")
def paper_data():
    return TrainingData.from_dataset(simulate_dataset("paper", dt=0.01), source="paper dt=0.01")


@pytest.fixture(scope="session")
def noisy_flight():
    """``(t, q, dq, ddq, tau)`` of a 12 s excitation flight (unequal inertias, dt 0.05), with
    torque noise of 1 % of its RMS: small regularised systems."""
    df = simulate_dataset("excitation", dt=0.05, duration=12.0, params=UNEQUAL)
    t, q, dq, ddq, tau = dataset_arrays(df)
    noisy = tau + np.random.default_rng(4).normal(0, 0.01 * np.sqrt(np.mean(tau**2)), tau.shape)
    return t, q, dq, ddq, noisy
