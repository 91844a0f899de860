"""The distributed sweep for real: two worker processes add trials to one PostgreSQL-backed study."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import optuna

ROOT = Path(__file__).resolve().parents[2]


def test_two_processes_share_a_postgresql_study(tmp_path, postgres_url):
    name = f"pg-{uuid.uuid4().hex[:8]}"
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    cmd = [
        sys.executable,
        "-m",
        "experiments.sweep",
        "--problem",
        "zdt1",
        "--generations",
        "3",
        "--budget",
        "400",
        "--ga-seeds",
        "1",
        "--trials",
        "3",
        "--task-backend",
        "serial",
        "--task-workers",
        "1",
        "--storage",
        postgres_url,
        "--study-name",
        name,
        "--resume",  # both add to one study (without it, each would start a new one)
    ]
    procs = [
        subprocess.Popen(
            [*cmd, "--out", str(tmp_path / f"w{k}")],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (_out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    study = optuna.load_study(study_name=name, storage=postgres_url)
    assert len(study.trials) == 6
    assert sorted(t.number for t in study.trials) == list(range(6))
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    assert len({tuple(sorted(t.params.items())) for t in study.trials}) == 6
    # each command's outputs describe the whole study (its own view when it finished)
    assert any("6 trial(s) in the study" in out for out, _ in outs)
