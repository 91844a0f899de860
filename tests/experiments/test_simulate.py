"""Tests of ``python -m experiments.simulate`` and the shared CLI helpers in ``experiments._cli``.

The data written by the command is compared with :func:`problems.quadrotor.physics.data.simulate_dataset`,
which ``tests/problems/quadrotor/test_data.py`` checks against an independent computation.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evo.config import ConfigError
from experiments import _cli
from experiments._cli import (
    ArgumentParser,
    UserError,
    existing_file,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
    run_main,
    unit_float,
)
from experiments.simulate import build_parser, main
from problems.quadrotor.physics import (
    COLUMNS,
    DatasetError,
    QuadrotorParams,
    load_dataset,
    simulate_dataset,
)

PROG = "python -m experiments.simulate"
ROOT = Path(__file__).resolve().parents[2]


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        run_main(main, argv)
    out, err = capsys.readouterr()
    return info.value.code, out, err


# ---------------------------------------------------------------- the command


def test_paper_dataset_written_with_one_line_summary(tmp_path, capsys):
    out = tmp_path / "paper.parquet"
    code, stdout, stderr = _run(
        ["--trajectory", "paper", "--dt", "0.01", "--out", str(out)], capsys
    )
    assert code == 0 and stderr == ""
    assert stdout.count("\n") == 1 and stdout.startswith(f"wrote 301 rows to {out}")
    df = load_dataset(out)
    assert len(df) == 301 and list(df.columns) == list(COLUMNS)
    assert df["t"].iloc[-1] == 3.0
    pd.testing.assert_frame_equal(df, simulate_dataset("paper", dt=0.01))
    assert os.listdir(tmp_path) == ["paper.parquet"]


def test_inertias_duration_and_csv(tmp_path, capsys):
    out = tmp_path / "r.csv"
    argv = ["--trajectory", "rest-to-rest", "--dt", "0.02", "--duration", "2", "--out", str(out)]
    code, stdout, _ = _run([*argv, "--Ix", "0.5", "--Iy", "0.7", "--Iz", "0.9"], capsys)
    assert code == 0 and "Ix 0.5 Iy 0.7 Iz 0.9" in stdout
    expected = simulate_dataset(
        "rest-to-rest", dt=0.02, duration=2.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    np.testing.assert_array_equal(load_dataset(out).to_numpy(), expected.to_numpy())


def test_noise_is_seeded_and_an_unseeded_run_prints_its_seed(tmp_path, capsys):
    a, b, c = (tmp_path / f"{n}.parquet" for n in "abc")
    base = ["--dt", "0.05", "--noise", "0.01"]
    assert _run([*base, "--seed", "7", "--out", str(a)], capsys)[0] == 0
    assert _run([*base, "--seed", "7", "--out", str(b)], capsys)[0] == 0
    pd.testing.assert_frame_equal(load_dataset(a), load_dataset(b))
    pd.testing.assert_frame_equal(load_dataset(a), simulate_dataset(dt=0.05, noise=0.01, seed=7))
    code, stdout, _ = _run([*base, "--out", str(c)], capsys)
    assert code == 0
    seed = int(stdout.split("seed ")[1].split(")")[0])
    pd.testing.assert_frame_equal(load_dataset(c), simulate_dataset(dt=0.05, noise=0.01, seed=seed))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--dt", "0"], "argument --dt: expected a positive finite number, got '0'"),
        (["--dt", "abc"], "argument --dt: expected a positive finite number, got 'abc'"),
        (["--Ix", "-0.6"], "argument --Ix: expected a positive finite number, got '-0.6'"),
        (["--Iy", "0"], "argument --Iy: expected a positive finite number, got '0'"),
        (["--Iz", "inf"], "argument --Iz: expected a positive finite number, got 'inf'"),
        (["--duration", "-1"], "argument --duration: expected a positive finite number"),
        (["--noise", "-1"], "argument --noise: expected a non-negative finite number, got '-1'"),
        (["--seed", "1.5"], "argument --seed: expected a non-negative integer, got '1.5'"),
        (["--trajectory", "loop"], "argument --trajectory: invalid choice: 'loop'"),
        (["--out", "data.txt"], "--out data.txt: unknown data set format '.txt'"),
        (
            ["--out", "nowhere/data.csv"],
            "nowhere/data.csv: cannot write, directory 'nowhere' does not exist",
        ),
        (["--plot", "afile"], "--plot afile: exists and is not a directory"),
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--dt", "1e-9"], "cannot simulate: dt = 1e-09 is too small for duration = 3.0"),
    ],
)
def test_bad_values_give_one_line_and_exit_2(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    full = ["--out", "ok.parquet", *argv] if "--out" not in argv else argv
    code, stdout, stderr = _run(full, capsys)
    assert code == 2
    assert stdout == ""
    assert stderr.count("\n") == 1, stderr
    assert stderr.startswith(f"{PROG}: error: ") and message in stderr, stderr
    assert "Traceback" not in stderr
    assert not (tmp_path / "ok.parquet").exists()


def test_missing_out_is_a_one_line_error(capsys):
    code, _, stderr = _run([], capsys)
    assert (
        code == 2
        and stderr == f"{PROG}: error: the following arguments are required: --out (see --help)\n"
    )


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for option in (
        "--trajectory",
        "--dt",
        "--duration",
        "--Ix",
        "--Iy",
        "--Iz",
        "--noise",
        "--seed",
        "--out",
        "--plot",
    ):
        assert option in text
    for word in (
        "paper",
        "rest-to-rest",
        "excitation",
        "Parquet".lower(),
        "atomically",
        "fig5_yaw.png",
    ):
        assert word in text.lower()


@pytest.mark.parametrize("trajectory", ["paper", "excitation"])
def test_plots_are_pngs(tmp_path, capsys, trajectory):
    figs = tmp_path / "figs" / "sub"
    argv = [
        "--trajectory",
        trajectory,
        "--dt",
        "0.05",
        "--duration",
        "2",
        "--out",
        str(tmp_path / "d.csv"),
    ]
    code, stdout, _ = _run([*argv, "--plot", str(figs)], capsys)
    assert code == 0 and stdout.rstrip().endswith(f"5 figures in {figs}")
    names = sorted(os.listdir(figs))
    assert names == [
        "fig1_profile.png",
        "fig2_torques.png",
        "fig3_roll.png",
        "fig4_pitch.png",
        "fig5_yaw.png",
    ]
    for name in names:
        data = (figs / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_module_entry_point_end_to_end(tmp_path):
    """The real ``python -m`` invocation: success, then a bad value without a traceback."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = tmp_path / "paper.parquet"
    ok = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.simulate",
            "--trajectory",
            "paper",
            "--dt",
            "0.01",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith(f"wrote 301 rows to {out}") and ok.stdout.count("\n") == 1
    assert len(load_dataset(out)) == 301
    bad = subprocess.run(
        [sys.executable, "-m", "experiments.simulate", "--dt", "0", "--out", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert (
        bad.stderr
        == f"{PROG}: error: argument --dt: expected a positive finite number, got '0' (see --help)\n"
    )


# ---------------------------------------------------------------- _cli: argparse types


@pytest.mark.parametrize(
    ("func", "good", "bad", "expected"),
    [
        (
            positive_int,
            [("1", 1), ("42", 42), (" 7 ", 7)],
            ["0", "-3", "1.5", "x", ""],
            "a positive integer",
        ),
        (non_negative_int, [("0", 0), ("5", 5)], ["-1", "2.0", "nan"], "a non-negative integer"),
        (
            positive_float,
            [("0.01", 0.01), ("3", 3.0), ("1e-3", 1e-3)],
            ["0", "-1", "nan", "inf", "x"],
            "a positive finite number",
        ),
        (
            non_negative_float,
            [("0", 0.0), ("2.5", 2.5)],
            ["-0.1", "inf", "abc"],
            "a non-negative finite number",
        ),
        (
            unit_float,
            [("0", 0.0), ("1", 1.0), ("0.8", 0.8)],
            ["1.01", "-0.01", "nan", "x"],
            r"a number in [0, 1]",
        ),
    ],
)
def test_argparse_types(func, good, bad, expected):
    for text, value in good:
        assert func(text) == value
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError) as info:
            func(text)
        assert str(info.value) == f"expected {expected}, got {text!r}"


def test_existing_file(tmp_path):
    f = tmp_path / "f.toml"
    f.write_text("")
    assert existing_file(str(f)) == f
    with pytest.raises(
        argparse.ArgumentTypeError,
        match=r"expected an existing file, got '.*nope' \(no such file\)",
    ):
        existing_file(str(tmp_path / "nope"))
    with pytest.raises(argparse.ArgumentTypeError, match=r"\(not a file\)"):
        existing_file(str(tmp_path))


def test_one_line_parser_error(capsys):
    parser = ArgumentParser(prog="tool")
    parser.add_argument("--n", type=positive_int)
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["--n", "0"])
    assert info.value.code == 2
    assert (
        capsys.readouterr().err
        == "tool: error: argument --n: expected a positive integer, got '0' (see --help)\n"
    )


# ---------------------------------------------------------------- _cli: run_main


def _raiser(exc: BaseException):
    def main(argv):
        raise exc

    return main


@pytest.mark.parametrize(
    ("exc", "line"),
    [
        (UserError("--ranker: unknown ranker 'x'"), "--ranker: unknown ranker 'x'"),
        (DatasetError("d.csv: missing column(s) t"), "d.csv: missing column(s) t"),
        (ConfigError("islands.size must be >= 2;\n got 1"), "islands.size must be >= 2; got 1"),
        (
            FileNotFoundError(2, "No such file or directory", "cfg.toml"),
            "No such file or directory: cfg.toml",
        ),
        (PermissionError(13, "Permission denied", "/root/x"), "Permission denied: /root/x"),
    ],
)
def test_run_main_turns_user_errors_into_one_line(capsys, exc, line):
    with pytest.raises(SystemExit) as info:
        run_main(_raiser(exc), [], prog="tool")
    assert info.value.code == 2
    assert capsys.readouterr().err == f"tool: error: {line}\n"


def test_run_main_interrupt_exit_codes_and_bugs(capsys):
    with pytest.raises(SystemExit) as info:
        run_main(_raiser(KeyboardInterrupt()), [], prog="tool")
    assert info.value.code == 130 and capsys.readouterr().err == "tool: interrupted\n"
    with pytest.raises(ZeroDivisionError):  # a bug keeps its traceback
        run_main(_raiser(ZeroDivisionError("boom")), [], prog="tool")
    with pytest.raises(ValueError, match="plain"):  # a plain ValueError is not a user error
        run_main(_raiser(ValueError("plain")), [], prog="tool")
    for returned, code in [(None, 0), (0, 0), (3, 3)]:
        with pytest.raises(SystemExit) as info:
            run_main(lambda argv, r=returned: r, [])
        assert info.value.code == code
    seen = []
    with pytest.raises(SystemExit):
        run_main(lambda argv: seen.append(argv), ["--x"])
    assert seen == [["--x"]]


def test_run_main_default_prog_is_the_module(capsys):
    with pytest.raises(SystemExit):
        run_main(main, ["--out", "x.txt"])
    assert capsys.readouterr().err.startswith(f"{PROG}: error: ")


def test_user_errors_tuple():
    errors = _cli.USER_ERRORS
    for cls in (UserError, FileNotFoundError, DatasetError, ConfigError):
        assert cls in errors
    with pytest.raises(AttributeError):
        _cli.NOT_THERE  # noqa: B018


def test_cli_module_import_is_light():
    code = "import sys, experiments._cli; print(sorted(m for m in ('pandas', 'numpy', 'problems.quadrotor.physics.data', 'matplotlib') if m in sys.modules))"
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert result.stdout.strip() == "[]"
