"""``experiments.identify --method rigid-body / greybox`` end to end, and the white-box beside
every method's result (issue 29)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from experiments import identify
from experiments._cli import UserError
from problems.quadrotor.cases import SINES, IdentificationCase
from problems.quadrotor.greybox import GreyBoxModel
from problems.quadrotor.physics import (
    QuadrotorParams,
    dataset_arrays,
    inverse_dynamics,
    save_dataset,
)
from problems.quadrotor.rigid_body import RigidBodyModel

GIMBAL = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9, gimbal_Iz=0.12)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("physical")
    case = IdentificationCase(
        name="g", description="", params=GIMBAL, flight=SINES, dt=0.04,
        train_window=(0.0, 16.0), test_window=(17.0, 27.0), noise=0.01, seed=1,
    )  # fmt: skip
    train, test = case.datasets()
    save_dataset(train, d / "train.parquet")
    save_dataset(test, d / "test.parquet")
    return d, test


def _identify(files, out, *extra):
    d, _ = files
    argv = ["--data", str(d / "train.parquet"), "--validate", str(d / "test.parquet")]
    assert identify.main([*argv, "--out", str(out), *extra]) == 0
    return json.loads((out / "summary.json").read_text())


def _test_error(model, test) -> float:
    _, q, dq, ddq, _ = dataset_arrays(test)
    tau = inverse_dynamics(q, dq, ddq, GIMBAL)
    return float(np.linalg.norm(model.torque(q, dq, ddq) - tau) / np.linalg.norm(tau))


def test_rigid_body_method_writes_its_tensor_and_errors(files, tmp_path, capsys):
    s = _identify(files, tmp_path / "rb", "--method", "rigid-body")
    assert "rigid-body: 6 linear parameters" in capsys.readouterr().out
    model = RigidBodyModel.from_dict(json.loads((tmp_path / "rb" / "model.json").read_text()))
    assert s["method"]["name"] == "rigid-body" and s["n_linear"] == 6
    assert s["method"]["tensor"]["Izz"] == pytest.approx(model.tensor[2, 2], rel=1e-12)
    assert _test_error(model, files[1]) == pytest.approx(s["test"]["relative_rms"], rel=1e-9)
    assert s["rigid_body"]["test"] == s["test"]
    assert s["inertia"]["truth"] == "the data set's simulation parameters"


def test_greybox_reports_the_correction_share_and_beats_the_white_box(files, tmp_path, capsys):
    s = _identify(files, tmp_path / "gb", "--method", "greybox")
    printed = capsys.readouterr().out
    assert "the fuzzy model is worth it" in printed and "rigid-body white-box" in printed
    model = GreyBoxModel.from_dict(json.loads((tmp_path / "gb" / "model.json").read_text()))
    assert _test_error(model, files[1]) == pytest.approx(s["test"]["relative_rms"], rel=1e-9)
    assert s["method"]["correction_share"] > 0.01
    assert s["method"]["chosen"]["correction"] is not None
    assert s["test"]["relative_rms"] < 0.2 * s["rigid_body"]["test"]["relative_rms"]


@pytest.mark.parametrize(
    "method, flag, value",
    [
        ("rigid-body", "--holdout", "final"),
        ("rigid-body", "--lambdas", "0.1"),
        ("greybox", "--structure", "2-4"),
        ("greybox", "--regularisation", "ridge"),
        ("greybox", "--generations", "3"),
        ("rigid-body", "--max-nfev", "2"),
        ("greybox", "--backend", "serial"),
    ],
)
def test_flags_a_physical_method_has_no_use_for_are_refused(files, tmp_path, method, flag, value):
    with pytest.raises(UserError, match=rf"^{flag}: not with --method {method}"):
        _identify(files, tmp_path / "x", "--method", method, flag, value)


def test_the_default_is_the_one_constant_and_runs_on_the_papers_data(tmp_path, capsys):
    out = tmp_path / "default"
    assert identify.main(["--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["method"]["name"] == identify.DEFAULT_METHOD == "greybox"
    # the paper's vehicle is a rigid body: the cross-validation needs no correction
    assert s["method"]["chosen"]["correction"] is None and s["method"]["correction_share"] == 0
    assert s["training"]["relative_rms"] < 1e-9 and s["inertia"]["worst_scaled"] < 1e-9
    assert "needs no fuzzy correction" in capsys.readouterr().out


def test_greybox_without_a_holdout_is_refused(files, tmp_path):
    with pytest.raises(UserError, match=r"^--holdout none: the grey-box"):
        _identify(files, tmp_path / "x", "--method", "greybox", "--holdout", "none")


def test_the_ga_methods_report_the_white_box_beside_their_model(files, tmp_path, capsys):
    d, _ = files
    toml = tmp_path / "tiny.toml"
    toml.write_text('[ga]\npreset = "nemes2016"\nislands = 2\nisland_size = 6\n')
    s = _identify(
        files, tmp_path / "gen", "--method", "generalising", "--generations", "0",
        "--config", str(toml), "--backend", "serial", "--no-progress", "--no-refine",
    )  # fmt: skip
    assert "rigid-body white-box test relative RMS error" in capsys.readouterr().out
    rb = s["rigid_body"]
    assert rb["physical"] and rb["unconstrained_valid"]
    assert rb["test"]["relative_rms"] > 0.01  # the gimbal: no rigid body
    assert rb["inertia"]["truth"] == s["inertia"]["truth"]


def test_greybox_ga_delivers_the_nested_choice_with_its_test_error(files, tmp_path, capsys):
    """--method greybox-ga: the GA on the correction, the nested choice recorded; the model's
    test error recomputed from model.json and the exact torques."""
    toml = tmp_path / "tiny.toml"
    toml.write_text('[ga]\npreset = "nemes2016"\nislands = 1\nisland_size = 6\n')
    out = tmp_path / "gga"
    s = _identify(
        files, out, "--method", "greybox-ga", "--config", str(toml), "--generations", "1",
        "--backend", "serial", "--quiet",
    )  # fmt: skip
    assert s["method"]["name"] == "greybox-ga"
    assert s["method"]["objectives"] == ["cv_mse", "n_correction"]
    nested = s["method"]["nested"]
    assert nested["chosen"] in ("ga", "greybox") and "outer_mse" in nested["greybox"]
    model = GreyBoxModel.from_dict(json.loads((out / "model.json").read_text()))
    assert _test_error(model, files[1]) == pytest.approx(s["test"]["relative_rms"], rel=1e-9)
    assert s["condition_number"] is None
    assert "greybox-ga" in capsys.readouterr().out
    with pytest.raises(UserError, match=r"^--structure: not with --method greybox-ga"):
        _identify(files, tmp_path / "x", "--method", "greybox-ga", "--structure", "2-4")


def test_greybox_ga_delivering_the_rigid_body_alone_prints_its_table(tmp_path, capsys):
    """On the paper's rigid, noise-free flight the nested choice keeps the deterministic
    grey-box, which chose the rigid body alone: no strength (None in summary.json); the table
    says so instead of failing after the outputs are written (was a TypeError)."""
    toml = tmp_path / "tiny.toml"
    toml.write_text('[ga]\npreset = "nemes2016"\nislands = 1\nisland_size = 6\n')
    out = tmp_path / "rigid"
    argv = ["--method", "greybox-ga", "--config", str(toml), "--generations", "0"]
    assert identify.main([*argv, "--backend", "serial", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["method"]["nested"]["chosen"] == "greybox"
    assert s["selection"]["regularisation"] is None
    assert re.search(r"regularisation strength\s+inf \(no correction\)", capsys.readouterr().out)
