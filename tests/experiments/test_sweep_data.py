"""The sweep records its data's digest: the same ``--data`` path holding other data is refused,
by the next run and by a trial that would load the replaced file (issue 11, item 3)."""

from __future__ import annotations

import json

import optuna
import pytest

from experiments import sweep
from experiments._cli import UserError
from experiments._problems import QuadrotorSpec, problem_spec
from problems.quadrotor.physics import (
    data_digest,
    dataset_arrays,
    save_dataset,
    simulate_dataset,
)

TORQUES = ["tau_phi", "tau_theta", "tau_psi"]


def _no_build(*_args, **_kwargs):
    raise AssertionError("the problem was built (its class searched) before the refusal")


def _args(path, out):
    return [
        "--data",
        str(path),
        "--generations",
        "1",
        "--budget",
        "30",
        "--ga-seeds",
        "1",
        "--trials",
        "1",
        "--task-backend",
        "serial",
        "--out",
        str(out),
    ]


def test_other_data_behind_the_same_path_is_refused(tmp_path, monkeypatch):
    df = simulate_dataset("excitation", dt=0.08, duration=16.0)  # 201 samples: a quick class search
    path = save_dataset(df, tmp_path / "flight.parquet")
    assert sweep.main(_args(path, tmp_path)) == 0
    study = optuna.load_study(
        study_name="ga-quadrotor",
        storage=sweep.make_storage(str(tmp_path / "ga-quadrotor" / "journal.log")),
    )
    recorded = study.user_attrs["settings"]["problem_options"]
    assert recorded["data_sha256"] == data_digest(*dataset_arrays(df))
    assert json.loads((tmp_path / "ga-quadrotor" / "best.json").read_text())["n_trials"] == 1

    other = df.copy()
    other[TORQUES] *= 1.01
    save_dataset(other, path)
    with monkeypatch.context() as patch:  # refused before any work on the other data
        patch.setattr(QuadrotorSpec, "build", _no_build)
        with pytest.raises(UserError, match=f"other data behind --data {path}"):
            sweep.main([*_args(path, tmp_path), "--resume"])
    save_dataset(df, path)  # the original data again: accepted
    assert sweep.main([*_args(path, tmp_path), "--resume"]) == 0


def test_a_trial_refuses_a_file_replaced_during_the_sweep(tmp_path):
    df = simulate_dataset("excitation", dt=0.08, duration=16.0)  # 201 samples: a quick class search
    path = save_dataset(df, tmp_path / "flight.parquet")
    digest = data_digest(*dataset_arrays(df))
    spec = problem_spec("quadrotor", data_path=str(path), data_sha256=digest)
    train, _ = spec.datasets()  # the data the study recorded: accepted
    assert data_digest(*dataset_arrays(train)) == digest
    other = df.copy()
    other[TORQUES] *= 1.01
    save_dataset(other, path)
    with pytest.raises(ValueError, match="the data changed since the study recorded them"):
        spec.build()
