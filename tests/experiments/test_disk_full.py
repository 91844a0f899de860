"""A full disk (here a file size limit, ``ulimit -f``) is one line, exit 2, and what fits is
kept (issue 26).

identify ended in an OSError traceback and a fresh run left no outputs; the sweep ended in 6
chained tracebacks.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from problems.quadrotor.fuzzy import load_model

ROOT = Path(__file__).resolve().parents[2]
LIMIT_BYTES = 40 * 1024  # a checkpoint or a journal soon outgrows it

COMMANDS = {
    # the paper's method on coarse data: a checkpoint of 160 KB, every other output below 40 KB
    "identify": ["experiments.identify", "--method", "paper", "--dt", "0.05", "--generations"]
    + ["1", "--backend", "serial", "--quiet"],
    "sweep": ["experiments.sweep", "--problem", "zdt1", "--trials", "30", "--generations", "3"]
    + ["--budget", "200", "--task-backend", "serial"],
}


def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT_BYTES, LIMIT_BYTES))


def _run(command: str, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    return subprocess.run(
        [sys.executable, "-m", *COMMANDS[command], "--out", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=_limit_file_size,
    )


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and "no room to write" in errors[0], proc.stderr
    return errors[0]


def test_a_sweep_writing_past_the_file_size_limit_is_one_line(tmp_path):
    _one_error_line(_run("sweep", tmp_path / "out"))
    backups = list(tmp_path.glob("out/*/journal.log.torn-*"))
    assert len({b.name for b in backups}) == len(backups)


def test_a_fresh_identify_past_the_file_size_limit_keeps_every_output_that_fits(tmp_path):
    """The checkpoint does not fit: the run goes on, and its model, summary and tables are
    written whole; the one error line names the checkpoint and the files kept."""
    out = tmp_path / "out"
    error = _one_error_line(_run("identify", out))
    assert "no room to write checkpoint/ in" in error
    assert "written whole: model.json, history.parquet, front.parquet, summary.json" in error
    assert not list((out / "checkpoint").glob("*"))  # no partial checkpoint, no temporary file
    summary = json.loads((out / "summary.json").read_text())
    assert summary["generations"] == 1
    model = load_model(out / "model.json")
    assert model.n_linear == summary["n_linear"]
    history = pd.read_parquet(out / "history.parquet")
    assert sorted(set(history["generation"])) == [0, 1]
    front = pd.read_parquet(out / "front.parquet")
    assert len(front) == summary["front_size"]
    assert np.isclose(summary["mse"], summary["training"]["mse"])
