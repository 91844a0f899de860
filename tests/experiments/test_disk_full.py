"""A full disk (here a file size limit, ``ulimit -f``) is one line, exit 2 (issue 26).

identify ended in an OSError traceback, the sweep in 6 chained tracebacks.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIMIT_BYTES = 40 * 1024  # a checkpoint or a journal soon outgrows it

COMMANDS = {
    "identify": [
        "experiments.identify",
        "--method",
        "smooth-ga",
        "--generations",
        "2",
        "--backend",
        "serial",
    ],
    "sweep": ["experiments.sweep", "--problem", "zdt1", "--trials", "30", "--generations", "3"]
    + ["--budget", "200", "--task-backend", "serial"],
}


def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT_BYTES, LIMIT_BYTES))


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_write_past_the_file_size_limit_is_one_line(tmp_path, command):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    proc = subprocess.run(
        [sys.executable, "-m", *COMMANDS[command], "--out", str(tmp_path / "out")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=_limit_file_size,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and "no room to write" in errors[0], proc.stderr
    backups = list(tmp_path.glob("out/*/journal.log.torn-*"))
    assert len({b.name for b in backups}) == len(backups)
