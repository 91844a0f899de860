"""Data set tests: the paper data set against an independent computation, noise, file round
trips, and every bad-input message.

The independent reference recomputes the paper trajectory from the note's closed-form crackle
profile, the attitude from the note's eq. 19 with derivatives by the Cauchy integral formula
(spectrally accurate, no finite differences), and the torques from the Lagrangian
tau = J ddq + (dJ/dt) dq - 1/2 d/dq (dq^T J dq) with J from the note's expanded entries and dJ/dq
by complex step.
"""

from __future__ import annotations

import math
import os
from math import factorial
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from problems.quadrotor.physics.data import (
    COLUMNS,
    MIN_ROWS,
    DatasetError,
    dataset_arrays,
    load_dataset,
    save_dataset,
    simulate_dataset,
    simulation_params,
    validate_dataset,
)
from problems.quadrotor.physics.model import QuadrotorParams

G_EARTH = 9.81


# ---------------------------------------------------------------- independent reference


def _cauchy(f, t0, kmax, radius=0.04, m=64):
    roots = np.exp(2j * np.pi * np.arange(m) / m)
    values = f(t0[:, None] + radius * roots[None, :])  # (N, m, 3)
    return [
        (values * roots[None, :, None] ** (-k)).mean(axis=1).real * factorial(k) / radius**k
        for k in range(kmax + 1)
    ]


def _paper_attitude(z, T=3.0):
    w = 2 * np.pi / T
    unit_T = T**5 / 120 - np.sin(w * T) / w**5 + T / w**4 - T**3 / (6 * w**2)
    r = (z**5 / 120 - np.sin(w * z) / w**5 + z / w**4 - z**3 / (6 * w**2)) / unit_T
    a = (z**3 / 6 + np.sin(w * z) / w**3 - z / w**2) / unit_T
    psi = 2 * np.pi * r
    norm = np.sqrt(a**2 + a**2 + (a + G_EARTH) ** 2)
    phi = np.arcsin((a * np.sin(psi) - a * np.cos(psi)) / norm)
    theta = np.arctan((a * np.cos(psi) + a * np.sin(psi)) / (a + G_EARTH))
    return np.stack([phi, theta, psi], axis=-1)


def _J(q, p):
    phi, theta = q[:, 0], q[:, 1]
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    D = np.zeros((q.shape[0], 3, 3), dtype=q.dtype)
    D[:, 0, 0] = p.Ix
    D[:, 0, 2] = D[:, 2, 0] = -p.Ix * st
    D[:, 1, 1] = p.Iy * cp**2 + p.Iz * sp**2
    D[:, 1, 2] = D[:, 2, 1] = (p.Iy - p.Iz) * cp * sp * ct
    D[:, 2, 2] = p.Ix * st**2 + p.Iy * sp**2 * ct**2 + p.Iz * cp**2 * ct**2
    return D


def _lagrangian_torques(q, dq, ddq, p, h=1e-30):
    dJ = np.empty((q.shape[0], 3, 3, 3))
    for k in range(3):
        qc = q.astype(complex)
        qc[:, k] += 1j * h
        dJ[..., k] = _J(qc, p).imag / h
    dJdt = np.einsum("nijk,nk->nij", dJ, dq)
    return (
        np.einsum("nij,nj->ni", _J(q, p), ddq)
        + np.einsum("nij,nj->ni", dJdt, dq)
        - 0.5 * np.einsum("ni,nijk,nj->nk", dq, dJ, dq)
    )


def _reference(t, p):
    q, dq, ddq = _cauchy(_paper_attitude, t, 2)
    return q, dq, ddq, _lagrangian_torques(q, dq, ddq, p)


# ---------------------------------------------------------------- simulate


@pytest.mark.parametrize(
    "params", [QuadrotorParams(), QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)], ids=["paper", "unequal"]
)
def test_paper_dataset_matches_independent_computation(params):
    df = simulate_dataset("paper", dt=0.01, params=params)
    assert list(df.columns) == list(COLUMNS)
    assert len(df) == 301
    assert df["t"].iloc[0] == 0.0 and df["t"].iloc[-1] == 3.0
    assert all(df[c].dtype == np.float64 for c in COLUMNS)
    t, q, dq, ddq, tau = dataset_arrays(df)
    rq, rdq, rddq, rtau = _reference(t, params)
    assert_allclose(q, rq, rtol=0, atol=1e-12)
    assert_allclose(dq, rdq, rtol=0, atol=1e-10 * np.abs(rdq).max())
    assert_allclose(ddq, rddq, rtol=0, atol=1e-9 * np.abs(rddq).max())
    # torques to 1e-9 relative (required), measured ~4e-14 (relative to each column's max)
    rel = np.abs(tau - rtau).max(axis=0) / np.abs(rtau).max(axis=0)
    assert np.all(rel < 1e-12), rel
    # torques from the exact reference attitude jets, too (tests inverse dynamics alone)
    assert_allclose(tau, _lagrangian_torques(q, dq, ddq, params), rtol=1e-12, atol=1e-12)


def test_other_trajectories_and_durations():
    df = simulate_dataset("rest-to-rest", dt=0.05, duration=2.0)
    assert len(df) == 41 and df["t"].iloc[-1] == pytest.approx(2.0)
    assert_allclose(df[["tau_phi", "tau_theta", "tau_psi"]].iloc[[0, -1]], 0.0, atol=1e-9)
    df = simulate_dataset("excitation", dt=0.1)
    assert len(df) == 101 and df["t"].iloc[-1] == pytest.approx(10.0)
    df = simulate_dataset("paper", dt=0.01, omega=3.0)
    assert len(df) == 301
    assert not np.allclose(df["tau_phi"], simulate_dataset("paper")["tau_phi"])


def test_noise_perturbs_only_torques_and_is_seeded():
    clean = simulate_dataset()
    a = simulate_dataset(noise=0.01, seed=3)
    b = simulate_dataset(noise=0.01, seed=3)
    c = simulate_dataset(noise=0.01, seed=np.random.SeedSequence(4))
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["tau_phi"], c["tau_phi"])
    exact = [col for col in COLUMNS if not col.startswith("tau_")]
    pd.testing.assert_frame_equal(a[exact], clean[exact])
    diff = (a - clean)[["tau_phi", "tau_theta", "tau_psi"]].to_numpy()
    assert 0.008 < diff.std() < 0.012
    assert abs(diff.mean()) < 0.002
    gen = np.random.default_rng(5)
    expected = (
        clean["tau_psi"].to_numpy() + np.random.default_rng(5).normal(0, 0.01, (301, 3))[:, 2]
    )
    assert_allclose(simulate_dataset(noise=0.01, seed=gen)["tau_psi"], expected, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, r"dt must be a positive finite number; got 0.0"),
        ({"dt": -0.01}, r"dt must be a positive finite number; got -0.01"),
        ({"duration": -3.0}, r"duration must be a positive finite number; got -3.0"),
        ({"noise": -1.0}, r"noise must be a non-negative finite number; got -1.0"),
        ({"noise": math.nan}, r"noise must be a non-negative finite number; got nan"),
        ({"noise": 0.1}, r"seed is required when noise > 0"),
        ({"noise": 0.1, "seed": -2}, r"seed must be a non-negative int.*got -2"),
        ({"noise": 0.1, "seed": 1.5}, r"seed must be a non-negative int.*got 1.5"),
        ({"trajectory": "loop"}, r"unknown trajectory 'loop'; valid trajectories are"),
        ({"bogus": 1}, r"unknown option\(s\) \['bogus'\]"),
        ({"params": {"Ix": 1}}, r"params must be a QuadrotorParams; got dict"),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        simulate_dataset(**kwargs)


# ---------------------------------------------------------------- files


@pytest.mark.parametrize("suffix", [".parquet", ".csv", ".CSV"])
def test_round_trip_is_exact(tmp_path, suffix):
    df = simulate_dataset("excitation", dt=0.05, duration=3.0, noise=0.01, seed=1)
    path = tmp_path / f"data{suffix}"
    assert save_dataset(df, path) == path
    back = load_dataset(path)
    assert list(back.columns) == list(COLUMNS)
    assert_array_equal(back.to_numpy(), df.to_numpy())
    assert os.listdir(tmp_path) == [path.name]  # no temporary file left behind


def test_simulation_metadata_survives_parquet(tmp_path):
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    df = simulate_dataset("paper", dt=0.05, params=params, noise=0.01, seed=11, omega=3.0)
    meta = df.attrs["simulation"]
    assert meta["trajectory"] == "paper" and meta["dt"] == 0.05 and meta["duration"] == 3.0
    assert meta["params"]["Iz"] == 0.9 and meta["noise"] == 0.01 and meta["seed"] == 11
    assert meta["options"] == {"omega": 3.0}
    save_dataset(df, tmp_path / "d.parquet")
    assert load_dataset(tmp_path / "d.parquet").attrs["simulation"] == meta
    seq = simulate_dataset(dt=0.5, noise=0.1, seed=np.random.SeedSequence(5))
    assert seq.attrs["simulation"]["seed"] == {"entropy": "5", "spawn_key": []}
    assert simulate_dataset(dt=0.5).attrs["simulation"]["seed"] is None


def test_save_overwrites_atomically_and_validates_first(tmp_path):
    path = tmp_path / "d.parquet"
    save_dataset(simulate_dataset(dt=0.1), path)
    bad = simulate_dataset(dt=0.1)
    bad.loc[3, "phi"] = np.nan
    with pytest.raises(DatasetError, match=r"data set to save: column 'phi' has a non-finite"):
        save_dataset(bad, path)
    assert len(load_dataset(path)) == 31  # the old file is untouched
    assert os.listdir(tmp_path) == ["d.parquet"]


def test_save_errors_name_the_file(tmp_path):
    df = simulate_dataset(dt=0.1)
    with pytest.raises(DatasetError, match=r"d\.txt: unknown data set format '\.txt'"):
        save_dataset(df, tmp_path / "d.txt")
    with pytest.raises(DatasetError, match=r"nowhere.*does not exist"):
        save_dataset(df, tmp_path / "nowhere" / "d.csv")


def _write_csv(path: Path, df: pd.DataFrame) -> Path:
    df.to_csv(path, index=False)
    return path


@pytest.fixture
def good() -> pd.DataFrame:
    return simulate_dataset(dt=0.1)


def test_load_missing_file(tmp_path):
    with pytest.raises(DatasetError, match=r"missing\.parquet: no such file"):
        load_dataset(tmp_path / "missing.parquet")


def test_load_directory_and_unknown_suffix(tmp_path):
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(DatasetError, match=r"dir\.csv: not a regular file"):
        load_dataset(tmp_path / "dir.csv")
    (tmp_path / "d.json").write_text("{}")
    with pytest.raises(
        DatasetError, match=r"d\.json: unknown data set format '\.json'; use one of"
    ):
        load_dataset(tmp_path / "d.json")


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_load_unreadable_file(tmp_path, suffix):
    path = tmp_path / f"junk{suffix}"
    path.write_bytes(b"\x00\x01 not a table \xff" if suffix == ".parquet" else b"")
    with pytest.raises(DatasetError, match=rf"junk\{suffix}: cannot read as {suffix[1:]}"):
        load_dataset(path)


def test_load_missing_column(tmp_path, good):
    path = _write_csv(tmp_path / "d.csv", good.drop(columns=["tau_theta", "dpsi"]))
    with pytest.raises(DatasetError, match=r"d\.csv: missing column\(s\) dpsi, tau_theta"):
        load_dataset(path)


def test_load_extra_column(tmp_path, good):
    path = tmp_path / "d.parquet"
    good.assign(speed=1.0).to_parquet(path)
    with pytest.raises(DatasetError, match=r"d\.parquet: unexpected column\(s\) speed"):
        load_dataset(path)


def test_load_non_numeric_column(tmp_path, good):
    df = good.astype({"theta": object})
    df.loc[2, "theta"] = "abc"
    path = _write_csv(tmp_path / "d.csv", df)
    with pytest.raises(DatasetError, match=r"d\.csv: column 'theta' must be numeric"):
        load_dataset(path)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_load_non_finite_value_names_column_and_row(tmp_path, good, value):
    good.loc[7, "ddtheta"] = value
    path = tmp_path / "d.parquet"
    good.to_parquet(path)
    with pytest.raises(
        DatasetError, match=r"d\.parquet: column 'ddtheta' has a non-finite value .* at row 7"
    ):
        load_dataset(path)


def test_load_empty_csv_cell_is_non_finite(tmp_path, good):
    path = _write_csv(tmp_path / "d.csv", good)
    lines = path.read_text().splitlines()
    cells = lines[5].split(",")
    cells[COLUMNS.index("tau_psi")] = ""
    lines[5] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"column 'tau_psi' has a non-finite value .* at row 4"):
        load_dataset(path)


@pytest.mark.parametrize("row", [1, 10])
def test_load_non_increasing_t_names_the_row(tmp_path, good, row):
    good.loc[row, "t"] = good.loc[row - 1, "t"]
    path = _write_csv(tmp_path / "d.csv", good)
    with pytest.raises(
        DatasetError, match=rf"d\.csv: column 't' must be strictly increasing; row {row} "
    ):
        load_dataset(path)


def test_load_too_few_rows(tmp_path, good):
    path = _write_csv(tmp_path / "d.csv", good.iloc[: MIN_ROWS - 1])
    with pytest.raises(
        DatasetError,
        match=rf"d\.csv: has {MIN_ROWS - 1} row\(s\); a data set needs at least {MIN_ROWS}",
    ):
        load_dataset(path)
    path = _write_csv(tmp_path / "e.csv", good.iloc[:0])
    with pytest.raises(DatasetError, match=r"e\.csv: has 0 row\(s\)"):
        load_dataset(path)


def test_validate_reorders_columns_and_casts(good):
    shuffled = good[list(reversed(COLUMNS))].astype({"t": np.float32})
    out = validate_dataset(shuffled)
    assert list(out.columns) == list(COLUMNS)
    assert out["t"].dtype == np.float64
    with pytest.raises(DatasetError, match="expected a pandas DataFrame; got ndarray"):
        validate_dataset(good.to_numpy())
    bools = good.assign(phi=good["phi"] > 0)
    with pytest.raises(DatasetError, match="column 'phi' must be numeric; got dtype bool"):
        validate_dataset(bools)


def test_dataset_error_is_a_value_error():
    assert issubclass(DatasetError, ValueError)


def test_dataset_arrays_shapes_and_order(good):
    t, q, dq, ddq, tau = dataset_arrays(good)
    assert t.shape == (31,) and q.shape == dq.shape == ddq.shape == tau.shape == (31, 3)
    for a in (t, q, dq, ddq, tau):
        assert a.dtype == np.float64 and a.flags.c_contiguous
    assert_array_equal(q[:, 1], good["theta"].to_numpy())
    assert_array_equal(ddq[:, 2], good["ddpsi"].to_numpy())
    assert_array_equal(tau[:, 0], good["tau_phi"].to_numpy())


def test_the_simulation_params_are_read_back_only_when_valid(tmp_path):
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    df = simulate_dataset("paper", dt=0.05, params=params)
    assert simulation_params(df) == params
    path = tmp_path / "data.parquet"
    save_dataset(df, path)
    assert simulation_params(load_dataset(path)) == params  # the file keeps them
    bare = df.copy()
    bare.attrs = {}
    assert simulation_params(bare) is None
    edited = df.copy()
    edited.attrs = {"simulation": {"params": {**df.attrs["simulation"]["params"], "Ix": -1.0}}}
    assert simulation_params(edited) is None
    edited.attrs = {"simulation": {"params": {"wingspan": 1.0}}}
    assert simulation_params(edited) is None
