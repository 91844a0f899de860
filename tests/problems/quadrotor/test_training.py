"""Training sets: construction from a data-set table, gene count, validation."""

import pytest

from problems.quadrotor.physics.data import dataset_arrays, simulate_dataset
from problems.quadrotor.solve.training import TrainingData


def test_paper_dataset_columns_round_trip():
    _, q, dq, ddq, tau = dataset_arrays(simulate_dataset("paper", dt=0.05))
    data = TrainingData(q, dq, ddq, tau)
    assert data.n_genes == 24 and data.regression.n_linear == 172


def test_training_data_rejects_bad_torques_and_too_few_samples():
    _, q, dq, ddq, tau = dataset_arrays(simulate_dataset("paper", dt=0.05))
    with pytest.raises(ValueError, match=r"tau must have shape \(61, 3\)"):
        TrainingData(q, dq, ddq, tau[:-1])
    bad = tau.copy()
    bad[3, 1] = float("nan")
    with pytest.raises(ValueError, match="tau must be finite"):
        TrainingData(q, dq, ddq, bad)
    with pytest.raises(ValueError, match="at least 58 samples"):
        TrainingData(q[:40], dq[:40], ddq[:40], tau[:40])
