"""identify's --out: one live run at a time, and bad --out / --dt values as one line (issue 26).

A second identify into a live run's --out deleted its checkpoint, both exited 0 and only the
second run's results remained; ``--out EXISTING_FILE`` and ``--dt 1e-9`` ended in tracebacks.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
IDENTIFY = [
    sys.executable,
    "-m",
    "experiments.identify",
    "--method",
    "smooth-ga",
    "--backend",
    "serial",
]


def _identify(*args, timeout=300):
    return subprocess.run(
        [*IDENTIFY, *args], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=timeout
    )


def _one_line_error(proc, needle):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_a_second_run_into_a_live_run_s_out_is_refused(tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen(
        # the paper's method on coarse data: a checkpoint within a second or two
        [*IDENTIFY, "--method", "paper", "--dt", "0.05", "--generations", "500", "--out", str(out)],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "checkpoint").exists() and time.monotonic() < deadline:
            assert first.poll() is None, "the first run ended early"
            time.sleep(0.2)
        assert (out / "checkpoint").exists(), "the first run wrote no checkpoint"
        second = _identify("--generations", "1", "--out", str(out))
        _one_line_error(second, f"--out {out}: a run is already writing there (pid {first.pid})")
        assert (out / "checkpoint").exists() and first.poll() is None
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)


def test_out_naming_a_file_is_one_line(tmp_path):
    (tmp_path / "FILE").write_text("x")
    _one_line_error(_identify("--generations", "1", "--out", str(tmp_path / "FILE")), "is a file")
    assert (tmp_path / "FILE").read_text() == "x"


def test_a_dt_giving_billions_of_samples_is_one_line(tmp_path):
    _one_line_error(
        _identify("--dt", "1e-9", "--out", str(tmp_path / "out")),
        "--dt 1e-09: dt = 1e-09 is too small",
    )


def test_every_method_respects_a_live_run_s_lock(tmp_path):
    """The deterministic methods (the default grey-box, rigid-body, smooth) clear --out too, so
    they take the same lock: a live run's outputs are never deleted under it."""
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path;"
            "from experiments._out_lock import lock_output_dir;"
            "lock_output_dir(Path(sys.argv[1])); print('held', flush=True); time.sleep(600)",
            str(out),
        ],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        (out / "summary.json").write_text('{"live": true}')  # the live run's last output
        for method in ("greybox", "rigid-body"):
            proc = subprocess.run(
                [sys.executable, "-m", "experiments.identify", "--method", method, "--dt", "0.05"]
                + ["--out", str(out)],
                cwd=ROOT,
                env=ENV,
                capture_output=True,
                text=True,
                timeout=300,
            )
            _one_line_error(proc, f"--out {out}: a run is already writing there (pid {holder.pid})")
        assert (out / "summary.json").read_text() == '{"live": true}'  # not removed
    finally:
        holder.kill()
        holder.wait(timeout=30)
