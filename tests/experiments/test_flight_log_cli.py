"""``experiments.simulate --log-form`` and ``experiments.identify`` on a flight log, end to end."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from experiments import identify, simulate

TOML = """
[ga]
preset = "nemes2016"
islands = 2
island_size = 6
"""
SIM = ["--trajectory", "excitation", "--Ix", "0.5", "--Iy", "0.7", "--Iz", "0.9", "--dt", "0.01"]


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    (d / "tiny.toml").write_text(TOML)
    common = [*SIM, "--duration", "8", "--noise", "0.03", "--seed", "4", "--log-form"]
    simulate.main([*common, "--angle-noise", "1e-3", "--out", str(d / "log.parquet")])
    simulate.main(
        [
            *common,
            "--angle-noise",
            "1e-3",
            "--quaternions",
            "--rotor-speeds",
            "--layout",
            "x",
            "--out",
            str(d / "quat.csv"),
        ]
    )
    simulate.main([*SIM, "--duration", "12", "--window", "9,12", "--out", str(d / "test.parquet")])
    return d


def test_simulate_writes_the_log_form(logs):
    log = pd.read_parquet(logs / "log.parquet")
    assert list(log.columns) == ["t", "phi", "theta", "psi", "tau_phi", "tau_theta", "tau_psi"]
    quat = pd.read_csv(logs / "quat.csv")
    assert list(quat.columns) == ["t", "qw", "qx", "qy", "qz", "w1", "w2", "w3", "w4"]
    assert np.all(quat[["w1", "w2", "w3", "w4"]].to_numpy() > 0)
    test = pd.read_parquet(logs / "test.parquet")
    assert test.t.iloc[0] == pytest.approx(9.0) and test.t.iloc[-1] == pytest.approx(12.0)
    assert "ddphi" in test.columns  # the default 13-column data set


def test_log_only_flags_need_the_log_form(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        from experiments._cli import run_main

        run_main(simulate.main, [*SIM, "--quaternions", "--out", str(tmp_path / "x.csv")])
    assert exc.value.code == 2
    assert "--quaternions: only with --log-form" in capsys.readouterr().err


def _identify(logs, out, *extra):
    argv = [
        "--method",
        "smooth-ga",
        "--config",
        str(logs / "tiny.toml"),
        "--generations",
        "1",
        "--max-nfev",
        "2",
        "--backend",
        "serial",
        "--max-samples",
        "250",
        "--lambdas",  # one regularisation strength: a class search 8 times cheaper
        "1e-3",
        "--out",
        str(out),
        *extra,
    ]
    assert identify.main(argv) == 0
    return json.loads((out / "summary.json").read_text())


def test_identify_estimates_the_derivatives_and_reports_them(logs, tmp_path, capsys):
    s = _identify(
        logs,
        tmp_path / "auto",
        "--data",
        str(logs / "log.parquet"),
        "--validate",
        str(logs / "test.parquet"),
    )
    d = s["derivatives"]
    assert d["chosen_by"] == "cross-validation" and d["method"] in ("savgol", "spline")
    assert d["samples_in"] == 801 and d["samples_out"] <= 250 and d["decimation"] >= 3
    assert (
        d["spec"] in d["candidates"] and min(d["candidates"].values()) == d["candidates"][d["spec"]]
    )
    noise = s["noise"]
    np.testing.assert_allclose(noise["angle_std"], 1e-3, rtol=0.15)
    np.testing.assert_allclose(noise["torque_std"], 0.03, rtol=0.15)
    assert isinstance(noise["reached"], bool) and noise["held_out_over_floor"] > 0
    out = capsys.readouterr()
    assert "derivatives (cross-validation)" in out.out and d["spec"] in out.out
    assert "held-out error / noise floor" in out.out
    # not a terminal: one progress line per report (first and last here)
    assert "generation 1/1:" in out.err and "left ~" in out.err


def test_an_override_and_the_quaternion_rotor_log_give_the_same_model(logs, tmp_path, capsys):
    spec = "savgol:window=41,order=5"
    a = _identify(
        logs,
        tmp_path / "euler",
        "--data",
        str(logs / "log.parquet"),
        "--derivatives",
        spec,
        "--quiet",
    )
    b = _identify(
        logs,
        tmp_path / "quat",
        "--data",
        str(logs / "quat.csv"),
        "--layout",
        "x",
        "--derivatives",
        spec,
        "--quiet",
    )
    assert a["derivatives"]["chosen_by"] == b["derivatives"]["chosen_by"] == "given"
    assert a["derivatives"]["spec"] == spec
    assert "generation" not in capsys.readouterr().err  # --quiet
    # the same chromosome is chosen and its errors agree to the conversions' accuracy
    assert a["objectives"]["holdout_mse"] == pytest.approx(b["objectives"]["holdout_mse"], rel=1e-2)
    assert a["training"]["relative_rms"] == pytest.approx(b["training"]["relative_rms"], rel=1e-2)


def test_derivatives_on_a_data_set_with_exact_derivatives_is_an_error(logs, tmp_path, capsys):
    from experiments._cli import run_main

    with pytest.raises(SystemExit) as exc:
        run_main(
            identify.main,
            [
                "--data",
                str(logs / "test.parquet"),
                "--derivatives",
                "spline",
                "--out",
                str(tmp_path / "x"),
                "--quiet",
            ],
        )
    assert exc.value.code == 2
    assert "exact rates and accelerations" in capsys.readouterr().err
