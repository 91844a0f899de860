"""Fixtures for the experiment commands' tests: a PostgreSQL storage URL for the distributed sweep.

CI (``.ci/run``) starts a throwaway server and exports ``FUZZYGA_POSTGRES_URL``. Without it, the
fixture starts one itself with ``.ci/postgres.sh`` (which installs Debian's postgresql package when
missing) in a temporary directory and stops it at the end of the session.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def postgres_url():
    url = os.environ.get("FUZZYGA_POSTGRES_URL")
    if url:
        yield url
        return
    pgdir = tempfile.mkdtemp(prefix="fuzzyga-pg-test.")
    os.chmod(pgdir, 0o755)
    port = str(random.Random(os.getpid()).randint(55000, 59000))
    script = str(ROOT / ".ci" / "postgres.sh")
    proc = subprocess.run(
        ["bash", script, "start", pgdir, port], capture_output=True, text=True, timeout=600
    )
    if proc.returncode != 0:
        pytest.fail(f"could not start PostgreSQL with {script}: {proc.stderr[-2000:]}")
    try:
        yield proc.stdout.strip().splitlines()[-1]
    finally:
        subprocess.run(["bash", script, "stop", pgdir], capture_output=True, timeout=120)


def run_module(module: str, args: list[str], cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """Run ``python -m <module> <args>`` as a user would (no Ray telemetry or auth), captured."""
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture
def run_command():
    """:func:`run_module` as a fixture: ``run_command("experiments.identify", [...])``."""
    return run_module


@pytest.fixture
def run_in_process(capsys):
    """``run_in_process(main, argv)``: ``run_main(main, argv)`` in this process, as ``python -m``
    runs it; returns ``(exit code, stderr)``. Any exception but the command's own exit escapes
    and fails the test (where a user would see a traceback); the ``python -m`` wiring has tests
    of its own."""
    from experiments._cli import run_main

    def run(main, argv: list[str]) -> tuple[int, str]:
        capsys.readouterr()
        with pytest.raises(SystemExit) as exited:
            run_main(main, argv)
        return exited.value.code, capsys.readouterr().err

    return run
