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
from experiments._cli import UserError
from problems.quadrotor.fuzzy import load_model
from problems.quadrotor.physics import (
    QuadrotorParams,
    dataset_arrays,
    inertia_matrix,
    inverse_dynamics,
    save_dataset,
    simulate_dataset,
)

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
    # a flight with unequal inertias: training window 0-12 s, test windows after it
    flight = simulate_dataset(
        "excitation", dt=0.05, duration=18.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    save_dataset(flight[flight.t <= 12.0].reset_index(drop=True), d / "train.parquet")
    save_dataset(flight[flight.t >= 13.0].reset_index(drop=True), d / "test.parquet")
    save_dataset(flight[flight.t >= 15.0].reset_index(drop=True), d / "test2.parquet")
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
            _args(
                files,
                out,
                2,
                "--method",
                "paper",
                "--validate",
                str(files / "validation.parquet"),
                "--plot",
            )
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "Nemes (2016)" in printed and "training MSE" in printed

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


def _generalising_args(files: Path, out: Path, generations: int, *extra: str) -> list[str]:
    return [*_args(files, out, generations), "--data", str(files / "train.parquet"), *extra]


def _smooth_ga_args(files: Path, out: Path, generations: int, *extra: str) -> list[str]:
    return _generalising_args(files, out, generations, "--method", "smooth-ga", *extra)


def model_partition_names(model):
    from problems.quadrotor.fuzzy import partition_names

    return partition_names(model.entries)


def test_smooth_ga_reports_selection_test_and_inertia_errors(files, tmp_path, capsys):
    out = tmp_path / "gen"
    test_file = files / "test.parquet"
    args = _smooth_ga_args(files, out, 2, "--validate", str(test_file))
    assert identify.main(args) == 0
    captured = capsys.readouterr()
    printed = captured.out
    for row in (
        "held-out relative RMS error (cross-validation)",
        "test relative RMS error",
        "worst D(q)",
    ):
        assert row in printed, row
    s = json.loads((out / "summary.json").read_text())
    # the GA on the smooth class, its final choice on the nested hold-out
    assert s["method"]["name"] == "smooth-ga" and s["method"]["family"] == "bspline4"
    assert s["method"]["objectives"] == [
        "holdout_mse", "holdout_max_abs_error", "log10_cond", "n_linear"
    ]  # fmt: skip
    nested = s["method"]["nested"]
    assert nested["chosen"] in ("ga", "class_search")
    assert nested["n_inner"] + nested["n_outer"] < len(pd.read_parquet(files / "train.parquet"))
    n_train = len(pd.read_parquet(files / "train.parquet"))
    # cross-validation: every training sample is held out once, and the refit uses them all
    assert s["selection"]["n_samples"] == s["selection"]["n_fit_samples"] == n_train
    assert s["selection"]["regularisation"] in s["method"]["regularisation"]["lambdas"]
    model = load_model(out / "model.json")
    # the summary's objectives are the delivered model's (the class search's own point when it
    # is chosen, not the front's last row)
    assert s["objectives"] == pytest.approx(model.provenance["objectives"], rel=1e-12)
    assert s["log10_condition_number"] == pytest.approx(s["objectives"]["log10_cond"])
    # training and test errors, recomputed from the files and the ground-truth dynamics
    for key, name in (("training", "train.parquet"), ("test", "test.parquet")):
        _, q, dq, ddq, _ = dataset_arrays(pd.read_parquet(files / name))
        tau = inverse_dynamics(q, dq, ddq, QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
        err = model.torque(q, dq, ddq) - tau
        assert np.linalg.norm(err) / np.linalg.norm(tau) == pytest.approx(
            s[key]["relative_rms"], rel=1e-6
        )
    # the truth was read from the data set's simulation parameters; on the training samples
    # (inside the grid's support) the entry errors cannot exceed the grid's by much
    assert s["inertia"]["truth"] == "the data set's simulation parameters"
    _, q, *_ = dataset_arrays(pd.read_parquet(files / "train.parquet"))
    J = inertia_matrix(q, QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    sample_err = np.max(np.abs(model.inertia_matrix(q) - J)) / np.max(np.abs(J))
    assert sample_err <= 2 * s["inertia"]["worst_scaled"] + 1e-3
    assert s["inertia"]["positive_definite"] == (s["inertia"]["min_eigenvalue"] > 0)
    # the model's narrow membership transitions, recomputed from its breakpoints, and the
    # warning printed when there are any
    want = [
        (name, round(float(z - a), 12))
        for name, b in zip(model_partition_names(model), model.breakpoints, strict=True)
        for a, z in zip(np.r_[0.0, b], np.r_[b, 1.0], strict=True)
        if z - a < 0.01
    ]
    got = [(r["partition"], round(r["width"], 12)) for r in s["steep_transitions"]]
    assert got == want
    assert ("membership transition(s) narrower than 1 %" in captured.err) == bool(want)


def test_structure_search_reports_and_saves_the_chosen_structure(files, tmp_path, capsys):
    out = tmp_path / "structure"
    args = _generalising_args(
        files, out, 1, "--method", "generalising", "--structure", "2-4", "--no-refine"
    )
    assert identify.main(args) == 0
    printed = capsys.readouterr().out
    assert "memberships chosen in 2-4" in printed
    s = json.loads((out / "summary.json").read_text())
    assert s["method"]["objectives"][-1] == "n_linear"
    assert s["method"]["structure_search"] == {"min_memberships": 2, "max_memberships": 4}
    model = load_model(out / "model.json")
    assert s["n_linear"] == model.n_linear == model.consequents.size
    per_entry = s["structure"]
    assert set(per_entry) == {"D11", "D12", "D13", "D22", "D23", "D33"}
    counts = [k for e in per_entry.values() for k in e["memberships"]]
    assert list(model.structure) == counts and all(2 <= k <= 4 for k in counts)
    assert sum(e["n_linear"] for e in per_entry.values()) == model.n_linear
    text = ", ".join(
        f"{n} {'x'.join(map(str, e['memberships']))}" for n, e in per_entry.items() if e["inputs"]
    )
    assert f"{text} ({model.n_linear})" in printed
    # the chosen model is the front's lowest held-out error, as without the search
    front = pd.read_parquet(out / "front.parquet")
    assert s["objectives"]["holdout_mse"] == pytest.approx(front["holdout_mse"].min())


def test_the_test_set_is_never_used_for_fitting_or_selection(files, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert (
        identify.main(_smooth_ga_args(files, a, 1, "--validate", str(files / "test.parquet"))) == 0
    )
    assert (
        identify.main(_smooth_ga_args(files, b, 1, "--validate", str(files / "test2.parquet"))) == 0
    )
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert sa["population_digest"] == sb["population_digest"]
    assert sa["test"] != sb["test"]
    assert (
        json.loads((a / "model.json").read_text())["consequents"]
        == json.loads((b / "model.json").read_text())["consequents"]
    )


def test_resume_continues_to_the_same_result(files, tmp_path):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert identify.main(_smooth_ga_args(files, straight, 3)) == 0
    assert identify.main(_smooth_ga_args(files, split, 1)) == 0
    assert identify.main(_smooth_ga_args(files, split, 3, "--resume")) == 0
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
        # a GA method: the default (greybox) refuses --resume before its checkpoint is looked for
        (
            lambda d, o: ["--method", "paper", "--resume", "--out", str(o)],
            "--resume: no checkpoint",
        ),
        (lambda d, o: ["--generations", "-3"], "--generations"),
        (lambda d, o: ["--method", "paper", "--holdout", "final"], "--holdout"),
        (lambda d, o: ["--holdout", "last:fraction=0.2"], "--holdout"),
        (lambda d, o: ["--lambdas", "1e-3,-1"], "--lambdas"),
        (lambda d, o: ["--structure", "7-2"], "--structure"),
        (lambda d, o: ["--method", "paper", "--structure", "2-5"], "--structure"),
        (lambda d, o: ["--method", "smooth", "--structure", "2-5"], "smooth chooses its own"),
        (lambda d, o: ["--method", "paper", "--evaluation-samples", "500"], "--evaluation-samples"),
        (lambda d, o: ["--evaluation-samples", "3"], "--evaluation-samples"),
        (lambda d, o: ["--true-inertia", "0.5,0.7"], "--true-inertia"),
        (lambda d, o: ["--holdout", "final:fraction=0.01,guard=100"], "leaves an empty fit part"),
    ],
)
def test_user_mistakes_exit_2_with_one_line(files, tmp_path, make_args, needle, run_in_process):
    (files / "bad.csv").write_text("t,phi\n0,1\n")
    (files / "bad.toml").write_text("[ga]\nislands = -1\n")
    argv = [*make_args(files, tmp_path / "empty"), "--no-progress"]
    code, err = run_in_process(identify.main, argv)
    assert code == 2, err
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_workers_with_the_serial_backend_is_a_one_line_error(tmp_path):
    proc = _run(
        ["--method", "smooth-ga", "--backend", "serial", "--workers", "2", "--out", str(tmp_path)]
    )
    assert proc.returncode == 2
    assert "--workers 2 needs a parallel backend" in proc.stderr
    assert "Traceback" not in proc.stderr


def _method_config(files: Path, name: str, table: str) -> Path:
    path = files / name
    path.write_text(TOML + "[method]\n" + table)
    return path


def test_the_configs_method_table_sets_the_method_and_a_given_flag_overrides_it(files, tmp_path):
    config = _method_config(
        files,
        "method.toml",
        'method = "generalising"\nholdout = "final:fraction=0.25"\nregularisation = "ridge"\n'
        "lambdas = [1e-4, 1e-3]\n",
    )
    out = tmp_path / "table"
    args = _generalising_args(files, out, 1, "--no-refine", "--lambdas", "1e-2")
    args[args.index("--config") + 1] = str(config)
    assert identify.main(args) == 0
    method = json.loads((out / "summary.json").read_text())["method"]
    assert method["name"] == "generalising" and method["holdout"]["kind"] == "final"
    assert method["regularisation"]["penalty"] == "ridge"  # from the table
    assert method["regularisation"]["lambdas"] == [1e-2]  # the flag, not the table


def test_the_configs_termination_generations_hold_unless_the_flag_is_given(files, tmp_path):
    # issue 26: [termination] generations = 1 was overridden by the --generations default (50)
    config = tmp_path / "termination.toml"
    config.write_text(TOML + "[termination]\ngenerations = 1\n")
    out = tmp_path / "config_generations"
    args = _args(files, out, 0, "--method", "paper", "--no-refine")
    at = args.index("--generations")
    del args[at : at + 2]  # no --generations flag
    args[args.index("--config") + 1] = str(config)
    assert identify.main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["generations"] == 1 and s["termination"]["generations"] == 1
    assert set(pd.read_parquet(out / "history.parquet")["generation"]) == {0, 1}
    # a given flag overrides the table; without either the default applies
    parser = identify.build_parser()
    flagged = parser.parse_args([*args, "--generations", "3"])
    assert identify._termination(flagged, identify._load_config(flagged)[1]).generations == 3
    plain = parser.parse_args(["--out", str(out)])
    assert identify._termination(plain, None).generations == identify.DEFAULT_GENERATIONS == 50


@pytest.mark.parametrize(
    ("table", "flags", "message"),
    [
        (
            'method = "paper"\nstructure = "2-5"\n',
            (),
            "[method] structure: only with --method generalising",
        ),
        ("lambdas = [1e-3, -1.0]\n", (), "[method] lambdas: lambdas must be a non-empty"),
        ('holdout = "none"\nregularisation = "none"\n', (), "[method] holdout: no hold-out"),
        ('holdout = "final"\n', ("--method", "paper"), "[method] holdout: only with --method"),
        (
            'method = "paper"\n',
            ("--holdout", "final"),
            "--holdout: only with --method generalising",
        ),
    ],
)
def test_a_bad_method_table_names_the_file_and_the_key(files, tmp_path, table, flags, message):
    config = _method_config(tmp_path, "method.toml", table)
    args = [*_args(files, tmp_path / "out", 1, *flags)]
    args[args.index("--config") + 1] = str(config)
    with pytest.raises(UserError) as info:
        identify.main(args)
    assert message in str(info.value)
    assert str(info.value).startswith(("--config", "--holdout"))


def test_smooth_method_chooses_a_class_and_reports_test_and_inertia_errors(files, tmp_path, capsys):
    out = tmp_path / "smooth"
    args = ["--method", "smooth", "--data", str(files / "train.parquet"), "--out", str(out)]
    assert identify.main([*args, "--validate", str(files / "test.parquet")]) == 0
    assert "method smooth" in capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    chosen = s["method"]["model_class"]
    assert chosen["family"] == "bspline4" and chosen["consequent_order"] == 1
    assert s["method"]["cv_mse"] == min(t["cv_mse"] for t in s["method"]["trials"])
    model = load_model(out / "model.json")
    assert model.family.spec == "bspline4" and model.provenance["model_class"] == chosen
    _, q, dq, ddq, _ = dataset_arrays(pd.read_parquet(files / "test.parquet"))
    tau = inverse_dynamics(q, dq, ddq, QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9))
    err = np.linalg.norm(model.torque(q, dq, ddq) - tau) / np.linalg.norm(tau)
    assert err == pytest.approx(s["test"]["relative_rms"], rel=1e-9)
    assert s["inertia"]["positive_definite"]
