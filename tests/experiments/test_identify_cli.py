"""End-to-end tests of ``python -m experiments.identify`` on a tiny budget (coarse paper data)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import identify
from problems.quadrotor.data import dataset_arrays, save_dataset, simulate_dataset
from problems.quadrotor.fuzzy_model import load_model
from problems.quadrotor.model import inverse_dynamics

ROOT = Path(__file__).resolve().parents[2]
TOML = """
[ga]
preset = "nemes2016"
islands = 2
island_size = 10
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    (d / "tiny.toml").write_text(TOML)
    save_dataset(simulate_dataset("excitation", dt=0.05, duration=2.0), d / "validation.parquet")
    return d


def _args(files: Path, out: Path, generations: int, *extra: str) -> list[str]:
    return [
        "--dt",
        "0.05",
        "--config",
        str(files / "tiny.toml"),
        "--generations",
        str(generations),
        "--max-nfev",
        "3",
        "--backend",
        "serial",
        "--no-progress",
        "--out",
        str(out),
        *extra,
    ]


def _run(args):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    return subprocess.run(
        [sys.executable, "-m", "experiments.identify", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_identify_writes_every_promised_output(files, tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        identify.main(
            _args(files, out, 2, "--validate", str(files / "validation.parquet"), "--plot")
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "Nemes (2016)" in printed and "mean square error" in printed

    s = json.loads((out / "summary.json").read_text())
    for key in (
        "mse",
        "max_abs_error",
        "condition_number",
        "validation_mse",
        "validation_max_abs_error",
        "generations",
        "evaluations",
        "cache_hits",
        "wall_seconds",
        "seed",
        "config",
        "population_digest",
    ):
        assert key in s, key
    assert s["generations"] == 2 and s["config"]["islands"] == 2
    assert len(s["population_digest"]) == 64

    # the saved model reproduces the reported errors, checked against the data directly
    model = load_model(out / "model.json")
    _, q, dq, ddq, tau = dataset_arrays(simulate_dataset("paper", dt=0.05))
    err = model.torque(q, dq, ddq) - tau
    assert np.mean(err**2) == pytest.approx(s["mse"], rel=1e-9)
    assert np.max(np.abs(err)) == pytest.approx(s["max_abs_error"], rel=1e-9)
    # and its validation errors against the truth computed by the ground-truth model
    val = pd.read_parquet(files / "validation.parquet")
    _, vq, vdq, vddq, _ = dataset_arrays(val)
    verr = model.torque(vq, vdq, vddq) - inverse_dynamics(vq, vdq, vddq)
    assert np.mean(verr**2) == pytest.approx(s["validation_mse"], rel=1e-6)

    history = pd.read_parquet(out / "history.parquet")
    assert set(history["generation"]) == {0, 1, 2}
    front = pd.read_parquet(out / "front.parquet")
    assert {"mse", "max_abs_error", "log10_cond", "gene_0", "gene_23"} <= set(front.columns)
    assert front["mse"].min() == pytest.approx(s["mse"], rel=1e-9)
    for fig in s["figures"]:
        assert Path(fig).stat().st_size > 1000


def test_resume_continues_to_the_same_result(files, tmp_path):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert identify.main(_args(files, straight, 3)) == 0
    assert identify.main(_args(files, split, 1)) == 0
    assert identify.main(_args(files, split, 3, "--resume")) == 0
    a = json.loads((straight / "summary.json").read_text())
    b = json.loads((split / "summary.json").read_text())
    assert a["population_digest"] == b["population_digest"]
    assert a["mse"] == b["mse"] and a["evaluations"] == b["evaluations"]


@pytest.mark.parametrize(
    ("make_args", "needle"),
    [
        (lambda d, o: ["--data", str(d / "missing.parquet")], "missing.parquet"),
        (lambda d, o: ["--data", str(d / "bad.csv")], "bad.csv"),
        (lambda d, o: ["--ranker", "nope", "--config", str(d / "tiny.toml")], "ranker"),
        (lambda d, o: ["--config", str(d / "bad.toml")], "bad.toml"),
        (lambda d, o: ["--resume", "--out", str(o)], "--resume"),
        (lambda d, o: ["--generations", "-3"], "--generations"),
    ],
)
def test_user_mistakes_exit_2_with_one_line(files, tmp_path, make_args, needle):
    (files / "bad.csv").write_text("t,phi\n0,1\n")
    (files / "bad.toml").write_text("[ga]\nislands = -1\n")
    proc = _run([*make_args(files, tmp_path / "empty"), "--no-progress"])
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_workers_with_the_serial_backend_is_a_one_line_error(tmp_path):
    proc = _run(["--backend", "serial", "--workers", "2", "--out", str(tmp_path), "--no-progress"])
    assert proc.returncode == 2
    assert "--workers 2 needs a parallel backend" in proc.stderr
    assert "Traceback" not in proc.stderr
