"""``python -m experiments.design_excitation``: outputs, reproduction by simulate, bad input."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pandas as pd
import pytest
from threadpoolctl import threadpool_limits

from experiments import design_excitation, simulate
from experiments._cli import run_main
from problems.excitation.assessment import Vehicle, assess_motion
from problems.excitation.design import ExcitationLimits
from problems.excitation.document import load_excitation
from problems.excitation.information import REFERENCE_CLASSES
from problems.quadrotor.physics import QuadrotorParams, dataset_arrays, load_dataset

SMALL = [
    "--generations", "1", "--duration", "3", "--dt", "0.1", "--terms", "1",
    "--max-yaw", "0.05", "--max-frequency", "0.4", "--Iz", "0.8", "--backend", "serial",
]  # fmt: skip


def _run(main, argv, capsys):
    with pytest.raises(SystemExit) as info:
        run_main(main, argv)
    out, err = capsys.readouterr()
    return info.value.code, out, err


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One small design: (output directory, printed text)."""
    out = tmp_path_factory.mktemp("design")
    printed = io.StringIO()
    with threadpool_limits(1), contextlib.redirect_stdout(printed):
        code = design_excitation.main([*SMALL, "--out", str(out)])
    assert code == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def designed(run):
    return run[0]


def test_writes_the_parameters_the_data_set_and_the_front(designed):
    for name in ("excitation.json", "excitation.parquet", "front.parquet", "history.parquet"):
        assert (designed / name).is_file()
    doc = json.loads((designed / "excitation.json").read_text())
    assert doc["vehicle"]["params"]["Iz"] == 0.8
    assert doc["assessment"]["violation"] == 0.0 and doc["assessment"]["flyable_fraction"] == 1.0
    # the recorded assessment is that of the written trajectory, recomputed independently here
    _, q, dq, ddq, _ = dataset_arrays(load_dataset(designed / "excitation.parquet"))
    limits = ExcitationLimits(duration=3, dt=0.1, terms=1, max_yaw=0.05, max_frequency=0.4)
    # the default class is the grey-box's: its D-criterion and condition number are the
    # correction's smooth class's
    assert doc["design"]["model_class"]["name"] == "greybox"
    vehicle = Vehicle(QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.8))
    a = assess_motion(q, dq, ddq, limits, vehicle, reference=REFERENCE_CLASSES["smooth"])
    np.testing.assert_allclose(doc["assessment"]["log10_cond"], a.information.log10_cond)
    assert a.violation == 0.0
    e = load_excitation(designed / "excitation.json")
    assert np.all(np.abs(q).max(axis=0) <= [0.5, 0.5, 0.05])
    assert e.terms == 1 and len(q) == 31


def test_simulate_reproduces_the_data_set_from_the_parameters(designed, tmp_path, capsys):
    out = tmp_path / "again.parquet"
    code, stdout, _ = _run(
        simulate.main,
        ["--excitation-params", str(designed / "excitation.json"), "--out", str(out)],
        capsys,
    )
    assert code == 0 and "trajectory excitation" in stdout and "Iz 0.8" in stdout
    pd.testing.assert_frame_equal(load_dataset(out), load_dataset(designed / "excitation.parquet"))
    # an explicit option overrides the file's
    code, _, _ = _run(
        simulate.main,
        [
            "--excitation-params",
            str(designed / "excitation.json"),
            "--dt",
            "0.05",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert code == 0 and len(load_dataset(out)) == 61


def test_simulate_rebuilds_a_ramped_excitation_from_its_file(tmp_path, capsys):
    from problems.excitation.dataset import excitation_dataset
    from problems.excitation.design import SineExcitation
    from problems.excitation.document import save_excitation
    from problems.quadrotor.physics import simulate_dataset

    e = SineExcitation(
        np.full((3, 1), 0.1), np.full((3, 1), 0.3), np.zeros((3, 1)), 2.0, 0.1, yaw_rate=3.0
    )
    save_excitation(e, tmp_path / "e.json")
    out = tmp_path / "ramped.parquet"
    code, _, _ = _run(
        simulate.main, ["--excitation-params", str(tmp_path / "e.json"), "--out", str(out)], capsys
    )
    assert code == 0
    df = load_dataset(out)
    pd.testing.assert_frame_equal(df, excitation_dataset(e), check_like=False)
    t = np.arange(21) * 0.1
    np.testing.assert_allclose(df["psi"], 0.1 * np.sin(2 * np.pi * 0.3 * t) + 3.0 * t, atol=1e-14)
    assert df.attrs["simulation"]["options"]["yaw_rate"] == 3.0
    # no ramp, no option: the data set's record is the former one
    plain = SineExcitation(e.amplitudes, e.frequencies, e.phases, 2.0, 0.1)
    assert "yaw_rate" not in excitation_dataset(plain).attrs["simulation"]["options"]
    former = simulate_dataset(
        "excitation", dt=0.1, duration=2.0, amplitudes=e.amplitudes.tolist(),
        frequencies=e.frequencies.tolist(), phases=e.phases.tolist(),
    )  # fmt: skip
    pd.testing.assert_frame_equal(excitation_dataset(plain), former)
    assert excitation_dataset(plain).attrs == former.attrs


def test_a_design_with_the_yaw_ramp_searches_and_writes_it(tmp_path):
    printed = io.StringIO()
    argv = [*SMALL, "--yaw-ramp", "--max-yaw-rate", "2.5", "--out", str(tmp_path)]
    with threadpool_limits(1), contextlib.redirect_stdout(printed):
        assert design_excitation.main(argv) == 0
    doc = json.loads((tmp_path / "excitation.json").read_text())
    assert doc["limits"]["yaw_ramp"] is True and doc["limits"]["max_yaw_rate"] == 2.5
    assert len(doc["design"]["genes"]) == 10  # 3 angles x 1 term x 3, and the yaw rate
    rate = doc["excitation"]["yaw_rate"]
    assert rate == pytest.approx(2.5 * doc["design"]["genes"][-1] / 4095)
    assert f"yaw ramp {rate:.3g} rad/s (at most 2.5)" in printed.getvalue()
    assert load_excitation(tmp_path / "excitation.json").yaw_rate == rate


def test_prints_the_design_beside_the_default_sines(run):
    lines = run[1].splitlines()
    assert lines[0].startswith("designed in") and "31 samples" in lines[0]
    assert lines[2].startswith("designed") and lines[3].startswith("default sum of sines")
    assert "100.0 %" in lines[2] and lines[4].startswith("condition number")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--objectives", "condition", "--select", "d-optimal"],
            "--select d-optimal: not among --objectives condition",
        ),
        (
            ["--objectives", "e-optimal"],
            "argument --objectives: expected distinct names among d-optimal, condition",
        ),
        (["--min-frequency", "2"], "min_frequency (2 Hz) must be below max_frequency (1 Hz)"),
        (["--terms", "9"], "terms must be an integer in [1, 8]; got 9"),
        (["--dt", "0"], "argument --dt: expected a positive finite number"),
    ],
)
def test_bad_input_is_one_line(argv, message, capsys, tmp_path):
    code, out, err = _run(design_excitation.main, [*argv, "--out", str(tmp_path)], capsys)
    assert code == 2 and message in err and err.count("\n") == 1


def test_no_feasible_design_and_out_being_a_file(capsys, tmp_path):
    with threadpool_limits(1):
        code, _, err = _run(
            design_excitation.main,
            [*SMALL[:-2], "--max-rate", "0.001", "--generations", "1", "--out", str(tmp_path)],
            capsys,
        )
    assert code == 2 and "no feasible excitation after 1 generations" in err
    target = tmp_path / "file"
    target.write_text("")
    code, _, err = _run(design_excitation.main, ["--out", str(target)], capsys)
    assert code == 2 and "exists and is not a directory" in err


def test_simulate_refuses_a_bad_parameters_file(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "fuzzygenetic-excitation-1", "excitation": {"dt": 0.1}}')
    code, _, err = _run(
        simulate.main,
        ["--excitation-params", str(bad), "--out", str(tmp_path / "x.parquet")],
        capsys,
    )
    assert code == 2 and "bad.json: excitation.duration: missing" in err


def test_excitation_errors_are_user_errors():
    from experiments import _cli
    from problems.excitation.choice import NoFeasibleDesign
    from problems.excitation.document import ExcitationDocumentError

    assert ExcitationDocumentError in _cli.USER_ERRORS and NoFeasibleDesign in _cli.USER_ERRORS


def test_a_design_for_representative_flights_records_their_prediction_error(tmp_path, capsys):
    from problems.excitation.information import reference_penalty
    from problems.excitation.prediction import RepresentativeFlights, prediction_error
    from problems.quadrotor.physics import save_dataset, simulate_dataset

    flight = tmp_path / "planned.parquet"
    save_dataset(simulate_dataset("excitation", dt=0.1, duration=3.0), flight)
    argv = [
        *SMALL,
        "--model-class",
        "paper",
        "--objectives",
        "prediction,condition",
        "--select",
        "prediction",
    ]
    printed = io.StringIO()
    with threadpool_limits(1), contextlib.redirect_stdout(printed):
        code = design_excitation.main(
            [*argv, "--representative", str(flight), "--out", str(tmp_path)]
        )
    assert code == 0
    doc = json.loads((tmp_path / "excitation.json").read_text())
    assert doc["design"]["objectives"] == ["prediction", "condition"]
    assert doc["assessment"]["representative_flights"]["names"] == [str(flight)]
    # the recorded error is the criterion of the written trajectory, recomputed here
    _, q, dq, ddq, _ = dataset_arrays(load_dataset(tmp_path / "excitation.parquet"))
    _, fq, fdq, fddq, _ = dataset_arrays(load_dataset(flight))
    flights = RepresentativeFlights.from_arrays({"f": (fq, fdq, fddq)})
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.8)
    want = 10.0 ** prediction_error(q, dq, ddq, flights, params, reference_penalty())
    # (the data set is simulated anew: its trajectory agrees with the design's to rounding)
    assert doc["assessment"]["prediction_error"] == pytest.approx(want, rel=1e-6)
    assert doc["default_sum_of_sines"]["prediction_error"] > 0
    lines = printed.getvalue().splitlines()
    assert "prediction" in lines[1] and lines[2].endswith(f"{100 * want:.3g} %")
    # the objective without flights, flights without the objective, and a missing file
    for extra, message in (
        (
            ["--representative", str(tmp_path / "missing.parquet")],
            f"--representative: {tmp_path / 'missing.parquet'}: no such file",
        ),
        ([], "the prediction objective needs representative flights"),
    ):
        code, _, err = _run(design_excitation.main, [*argv, *extra, "--out", str(tmp_path)], capsys)
        assert code == 2 and message in err and err.count("\n") == 1
    code, _, err = _run(
        design_excitation.main,
        [*SMALL, "--representative", str(flight), "--out", str(tmp_path)],
        capsys,
    )
    assert code == 2 and "representative flights are only used by it" in err


def test_a_design_for_noisy_identification_records_the_expected_error(tmp_path, capsys):
    from problems.excitation.information import reference_penalty
    from problems.excitation.prediction import RepresentativeFlights, prediction_error
    from problems.quadrotor.physics import save_dataset, simulate_dataset

    flight = tmp_path / "planned.parquet"
    save_dataset(simulate_dataset("excitation", dt=0.1, duration=3.0), flight)
    argv = [
        *SMALL,
        "--model-class",
        "paper",
        "--objectives",
        "prediction",
        "--select",
        "prediction",
        "--noise",
        "0.02",
    ]
    with threadpool_limits(1), contextlib.redirect_stdout(io.StringIO()):
        code = design_excitation.main(
            [*argv, "--representative", str(flight), "--out", str(tmp_path)]
        )
    assert code == 0
    doc = json.loads((tmp_path / "excitation.json").read_text())
    assert doc["assessment"]["prediction_noise"] == 0.02
    _, q, dq, ddq, _ = dataset_arrays(load_dataset(tmp_path / "excitation.parquet"))
    _, fq, fdq, fddq, _ = dataset_arrays(load_dataset(flight))
    flights = RepresentativeFlights.from_arrays({"f": (fq, fdq, fddq)})
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.8)
    L = reference_penalty()
    from problems.quadrotor.solve import DEFAULT_LAMBDAS

    want = 10.0 ** prediction_error(
        q, dq, ddq, flights, params, L, noise=0.02, lambdas=DEFAULT_LAMBDAS
    )
    assert doc["assessment"]["prediction_error"] == pytest.approx(want, rel=1e-6)
    assert want > 10.0 ** prediction_error(q, dq, ddq, flights, params, L)
    code, _, err = _run(
        design_excitation.main, [*SMALL, "--noise", "0.02", "--out", str(tmp_path)], capsys
    )
    assert code == 2 and "--noise 0.02: only the prediction objective uses it" in err
    assert err.count("\n") == 1


def test_writes_the_flight_against_the_limits_as_a_figure(designed):
    png = (designed / "excitation.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_a_design_in_the_default_identifications_class_on_drawn_flights(tmp_path, capsys):
    from problems.excitation.flight_distribution import design_representatives
    from problems.excitation.prediction import prediction_error

    argv = [*SMALL, "--model-class", "smooth", "--objectives", "prediction,d-optimal",
            "--select", "prediction", "--representative-draws", "2", "--noise", "0.01",
            "--out", str(tmp_path)]  # fmt: skip
    with threadpool_limits(1):
        code, out, _ = _run(design_excitation.main, argv, capsys)
    assert code == 0 and "bspline4 with 2 knots" in out
    doc = json.loads((tmp_path / "excitation.json").read_text())
    assert doc["design"]["model_class"]["family"] == "bspline4"
    # the recorded criterion is the expected error of the written flight on the drawn flights
    _, q, dq, ddq, _ = dataset_arrays(load_dataset(tmp_path / "excitation.parquet"))
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.8)
    smooth = REFERENCE_CLASSES["smooth"]
    from problems.quadrotor.solve import DEFAULT_LAMBDAS

    want = 10.0 ** prediction_error(
        q, dq, ddq, design_representatives(2, vehicle=Vehicle(params)), params, smooth.penalty(),
        noise=0.01, lambdas=DEFAULT_LAMBDAS, reference=smooth,
    )  # fmt: skip
    # not to the last bit: the weakest strengths' normal matrices have condition numbers near
    # 1e11 in this rank-deficient class, so BLAS threading moves the last digits
    assert doc["assessment"]["prediction_error"] == pytest.approx(want, rel=1e-5)
    code, _, err = _run(
        design_excitation.main,
        [*argv[:-2], "--representative", "x.parquet", "--out", str(tmp_path / "b")],
        capsys,
    )
    assert code == 2 and "give one of them" in err


def test_a_design_in_the_greybox_class_records_its_expected_error(tmp_path, capsys):
    from problems.excitation.flight_distribution import design_representatives
    from problems.excitation.greybox_error import greybox_error

    argv = [*SMALL, "--objectives", "prediction", "--select", "prediction",
            "--representative-draws", "2", "--noise", "0.01", "--out", str(tmp_path)]  # fmt: skip
    with threadpool_limits(1):
        code, _, _ = _run(design_excitation.main, argv, capsys)
    assert code == 0
    doc = json.loads((tmp_path / "excitation.json").read_text())
    assert doc["design"]["model_class"]["name"] == "greybox"  # the default class
    _, q, dq, ddq, _ = dataset_arrays(load_dataset(tmp_path / "excitation.parquet"))
    params = QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.8)
    flights = design_representatives(2, vehicle=Vehicle(params))
    want = 10.0 ** greybox_error(q, dq, ddq, flights, params, 0.01)
    assert doc["assessment"]["prediction_error"] == pytest.approx(want, rel=1e-9)
    code, _, err = _run(design_excitation.main, [*argv[:-4], "--out", str(tmp_path / "b")], capsys)
    assert code == 2 and "noise must be > 0" in err


def test_select_product_needs_both_prediction_objectives(tmp_path, capsys):
    argv = [*SMALL, "--objectives", "prediction", "--select", "product", "--noise", "0.01",
            "--representative-draws", "2", "--out", str(tmp_path)]  # fmt: skip
    code, _, err = _run(design_excitation.main, argv, capsys)
    assert code == 2 and "--select product: needs prediction and uniform-ls" in err
