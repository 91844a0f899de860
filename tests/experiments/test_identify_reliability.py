"""``python -m experiments.identify`` never resumes silently wrong, never gives a traceback for a
bad file, and never reports nonsense as a result (issue 11, items 3, 7 and 10). Tiny budgets:
the paper's method, 2 islands of 10, 1-2 generations on coarse paper data."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments import identify
from experiments._cli import UserError
from problems.quadrotor.physics import DatasetError, save_dataset, simulate_dataset

TORQUES = ["tau_phi", "tau_theta", "tau_psi"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify-reliability")
    (d / "tiny.toml").write_text('[ga]\npreset = "nemes2016"\nislands = 2\nisland_size = 10\n')
    (d / "huge.toml").write_text(
        '[ga]\npreset = "nemes2016"\nislands = 100000\nisland_size = 100000\n'
    )
    paper = simulate_dataset("paper", dt=0.05)
    save_dataset(paper, d / "a.parquet")
    other = paper.copy()
    other[TORQUES] *= 1.01
    save_dataset(other, d / "b.parquet")
    quiet = paper.copy()
    quiet[TORQUES] *= 1e-3  # any model meets the paper's absolute MSE target on these
    save_dataset(quiet, d / "quiet.parquet")
    wider = paper.copy()
    wider["phi"] *= 1.5  # a test set reaching beyond the training range
    save_dataset(wider, d / "wider.parquet")
    return d


def _args(files: Path, out: Path, generations: int, *extra: str) -> list[str]:
    return [
        "--method",
        "paper",
        "--config",
        str(files / "tiny.toml"),
        "--generations",
        str(generations),
        "--max-nfev",
        "2",
        "--backend",
        "serial",
        "--no-progress",
        "--out",
        str(out),
        *extra,
    ]


def test_resume_on_other_data_is_refused_naming_the_data(files, tmp_path):
    out = tmp_path / "run"
    assert identify.main(_args(files, out, 1, "--data", str(files / "a.parquet"))) == 0
    with pytest.raises(UserError, match="the training data differ") as info:
        identify.main(_args(files, out, 2, "--data", str(files / "b.parquet"), "--resume"))
    assert "option" not in str(info.value)  # only the data changed
    # the same data under another name resumes
    renamed = files / "a-copy.parquet"
    renamed.write_bytes((files / "a.parquet").read_bytes())
    assert identify.main(_args(files, out, 2, "--data", str(renamed), "--resume")) == 0


def test_resume_with_other_problem_options_is_refused_naming_the_option(files, tmp_path):
    out = tmp_path / "run"
    assert identify.main(_args(files, out, 1, "--max-nfev", "1")) == 0
    with pytest.raises(UserError, match=r"problem option refine: True in the checkpoint, False"):
        identify.main(_args(files, out, 2, "--max-nfev", "1", "--no-refine", "--resume"))
    with pytest.raises(UserError, match=r"problem option max_nfev: 1 in the checkpoint, 2 now"):
        identify.main(_args(files, out, 2, "--resume"))


def test_resume_with_fewer_generations_than_the_checkpoint_is_refused(files, tmp_path):
    out = tmp_path / "run"
    assert identify.main(_args(files, out, 2)) == 0
    with pytest.raises(UserError, match="at generation 2, past the 1 generations asked for"):
        identify.main(_args(files, out, 1, "--resume"))


@pytest.mark.parametrize("damage", ["empty", "truncated", "bit-flipped"])
def test_a_damaged_checkpoint_is_a_one_line_error(files, tmp_path, damage, run_in_process):
    out = tmp_path / "run"
    assert identify.main(_args(files, out, 1)) == 0
    path = out / "checkpoint" / "checkpoint.npz"
    data = path.read_bytes()
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    else:
        flipped = bytearray(data)
        flipped[len(data) // 2] ^= 0x01
        path.write_bytes(bytes(flipped))
    code, err = run_in_process(identify.main, _args(files, out, 2, "--resume"))
    assert code == 2, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert str(path) in err


@pytest.mark.parametrize(
    ("make", "needle", "error"),
    [
        (lambda df: df.assign(tau_phi=df.tau_phi * 1e300), "column 'tau_phi' has", DatasetError),
        (lambda df: df.assign(phi=df.phi * 1e150), "column 'phi' has", DatasetError),
        (lambda df: df.iloc[:40].reset_index(drop=True), "use at least 58 samples", UserError),
        (lambda df: df.assign(phi=0.06), r"range of phi must be non-empty; got \[0.06", UserError),
        (
            lambda df: df.assign(**{c: df[c] * 1e-300 for c in df.columns if c != "t"}),
            "every torque is below",
            UserError,
        ),
    ],
)
def test_bad_training_data_is_refused_before_the_run(files, tmp_path, make, needle, error):
    path = tmp_path / "bad.parquet"
    df = make(simulate_dataset("paper", dt=0.05))
    df.to_parquet(path)  # not through save_dataset, which validates
    with pytest.raises(error, match=needle):
        identify.main(_args(files, tmp_path / "out", 1, "--data", str(path)))
    assert not (tmp_path / "out" / "checkpoint").exists()  # refused before any GA work


def test_an_oversized_config_is_a_one_line_error(files, tmp_path, run_command):
    args = [*_args(files, tmp_path, 1), "--config", str(files / "huge.toml")]
    proc = run_command("experiments.identify", args)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "at most 1,000,000" in proc.stderr and "Traceback" not in proc.stderr


def test_the_paper_target_is_never_claimed_on_other_data(files, tmp_path, capsys):
    out = tmp_path / "quiet"
    assert identify.main(_args(files, out, 1, "--data", str(files / "quiet.parquet"))) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["mse"] < 5e-7  # the absolute target is met on these scaled torques...
    assert s["generation_reaching_paper_mse"] is None  # ...but means nothing, so not claimed
    assert s["paper_target_applies"] is False
    assert "n/a (not the paper's data)" in capsys.readouterr().out


def test_test_data_outside_the_training_range_is_reported(files, tmp_path, capsys):
    out = tmp_path / "wider"
    train = simulate_dataset("paper", dt=0.05)
    args = _args(files, out, 1, "--dt", "0.05", "--validate", str(files / "wider.parquet"))
    assert identify.main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    lo, hi = train["phi"].min(), train["phi"].max()
    phi = 1.5 * train["phi"].to_numpy()
    outside = (phi < lo) | (phi > hi)
    cov = s["test_range_coverage"]
    assert cov["fraction_outside"] == pytest.approx(outside.mean())
    assert cov["max_excess"] == pytest.approx(
        max((phi.max() - hi) / (hi - lo), (lo - phi.min()) / (hi - lo))
    )
    err = capsys.readouterr().err
    assert f"{100 * outside.mean():.1f} % of the test samples lie outside" in err
    # a test set inside the range: no warning, fraction 0
    inside = _args(files, tmp_path / "inside", 1, "--dt", "0.05")
    assert identify.main([*inside, "--validate", str(files / "a.parquet")]) == 0
    s = json.loads((tmp_path / "inside" / "summary.json").read_text())
    assert s["test_range_coverage"]["fraction_outside"] == 0.0
    assert "outside the training" not in capsys.readouterr().err


def test_a_fresh_run_removes_the_previous_outputs_first(files, tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert identify.main(_args(files, out, 1)) == 0
    assert (out / "summary.json").exists()

    def interrupted(**kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(identify, "_run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        identify.main(_args(files, out, 2))
    # nothing of the earlier run is left to be mistaken for this one's
    for name in ("summary.json", "model.json", "history.parquet", "front.parquet"):
        assert not (out / name).exists(), name
    assert not (out / "checkpoint" / "checkpoint.npz").exists()
    assert "were removed" in capsys.readouterr().out
