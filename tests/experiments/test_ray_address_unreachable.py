"""A ``--ray-address`` where no cluster answers is a one-line error within seconds (issue 26).

``127.0.0.1:1`` used to hang identify for more than 300 s and the sweep for more than 120 s;
``ray://127.0.0.1:1`` and ``auto`` without a cluster ended in a ConnectionError traceback
(``auto`` is tested through ``RAY_ADDRESS``: on a shared machine some cluster may be running).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

COMMANDS = {
    "identify": ["experiments.identify", "--method", "smooth-ga", "--generations", "1"],
    "sweep": ["experiments.sweep", "--problem", "zdt1", "--trials", "1", "--task-backend", "ray"],
}


@pytest.mark.parametrize("address", ["127.0.0.1:1", "ray://127.0.0.1:1", "auto"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_address_without_a_cluster_is_a_one_line_error(tmp_path, command, address):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    # "auto" would take any cluster running on this machine (another session's): it is given
    # one that is not there through RAY_ADDRESS, which Ray reads first
    env["RAY_ADDRESS"] = "127.0.0.1:1"
    args = [*COMMANDS[command], "--ray-address", address, "--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,  # it hung for minutes before; now it fails after one TCP connection
    )
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and f"--ray-address {address}" in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr
