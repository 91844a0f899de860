"""Connecting the Ray backend by address to a cluster started with ``ray start --head``.

Slow (about 15 s): the test starts its own single-CPU head node on free loopback ports with a
private temporary directory, with the flags and environment of the README's one-machine
recipe, checks with ``ss`` that every server of that head listens on loopback only, runs the backend in a separate Python process (so it cannot
collide with the session's local Ray), connects once by ``host:port`` and once through the Ray
client (``ray://host:port``), and checks that closing the backend leaves the cluster running.
The head is stopped in ``finally`` by signalling the process group this test started (never
``ray stop``, which would stop every Ray on the machine, including other users').
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from ray_processes import (
    LOOPBACK_HOSTS,
    leftover_processes,
    listening_sockets,
    processes_in_group,
    processes_mentioning,
    stop_process_group,
)
from toy_problems import ToyProblem, toy_genes

from evo.backends.serial import SerialBackend

HERE = Path(__file__).resolve().parent
RAY_EXE = Path(sys.executable).with_name("ray")

CLIENT_SCRIPT = r"""
import json, sys
import numpy as np
import ray
from toy_problems import ToyProblem, toy_genes
from evo.backends.ray import RayBackend

address, client_address = sys.argv[1], sys.argv[2]
genes = toy_genes(10, seed=11)
out = {}
for label, addr in [("gcs", address), ("client", client_address)]:
    # The head starts one Ray client server process per client connection; on a loaded machine
    # its start-up can miss Ray's deadline (ConnectionAbortedError): connect once more.
    for attempt in range(2):
        try:
            backend = RayBackend(workers=1, address=addr)
            backend.start(ToyProblem())
            break
        except ConnectionError:
            if attempt == 1 or label != "client":
                raise
    with backend:
        result = backend.evaluate(genes)
        out[label] = {
            "objectives": result.objectives.tolist(),
            "genes": result.genes.tolist(),
            "cpus": ray.cluster_resources().get("CPU"),
        }
    out[label + "_connected_after_close"] = ray.is_initialized()
ray.init(address=address)  # the cluster must still be up after both backends closed
out["alive_after_close"] = ray.get(ray.remote(lambda: 42).remote()) == 42
ray.shutdown()
print("RESULT " + json.dumps(out))
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def head_logs(temp_dir: str, tail: int = 1500) -> str:
    """The end of the head's client-server and raylet logs, for a failure message."""
    logs = Path(temp_dir) / "session_latest" / "logs"
    out = []
    for pattern in ("ray_client_server*", "raylet.err", "gcs_server.err"):
        for path in sorted(logs.glob(pattern)):
            text = path.read_text(errors="replace")[-tail:]
            if text.strip():
                out.append(f"\n--- {path.name} ---\n{text}")
    return "".join(out)


@pytest.mark.slow
def test_connect_by_address_to_a_ray_start_head_cluster():
    port, client_port = free_port(), free_port()
    temp_dir = tempfile.mkdtemp(prefix="evo-ray-", dir="/tmp")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    env.update(RAY_AUTH_MODE="disabled", RAY_USAGE_STATS_ENABLED="0")
    env["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"  # loopback only
    # the client server waits this long for the server it starts per ray:// client (Ray's
    # default 30 s ran out once at load 5, with two benchmarks beside the suite)
    env["RAY_CLIENT_SERVER_CHECK_CHANNEL_TIMEOUT_S"] = "90"
    head = subprocess.Popen(
        [str(RAY_EXE), "start", "--head", "--block", f"--port={port}",
         f"--ray-client-server-port={client_port}", "--num-cpus=1", "--include-dashboard=false",
         "--node-ip-address=127.0.0.1", f"--temp-dir={temp_dir}", "--disable-usage-stats"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    try:
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 40
        while True:  # ready when `ray status` answers
            status = subprocess.run(
                [str(RAY_EXE), "status", f"--address={address}"], env=env, capture_output=True
            )
            if status.returncode == 0:
                break
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start --head did not come up: {head.stderr.read()!r}")
            time.sleep(1)
        client = subprocess.run(
            [sys.executable, "-c", CLIENT_SCRIPT, address, f"ray://127.0.0.1:{client_port}"],
            env=env, capture_output=True, text=True, timeout=240, cwd=HERE,
        )  # fmt: skip
        lines = [ln for ln in client.stdout.splitlines() if ln.startswith("RESULT ")]
        assert client.returncode == 0 and lines, client.stderr[-3000:] + head_logs(temp_dir)
        out = json.loads(lines[-1][len("RESULT ") :])
        # the head after serving both clients: every server it started is up
        head_pids = set(processes_in_group(head.pid)) | set(processes_mentioning(temp_dir))
        head_sockets = listening_sockets(head_pids)
    finally:
        stop_process_group(head, temp_dir)
        leftovers = leftover_processes(head, temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
    assert leftovers == []  # the cluster this test started is gone
    # the README's recipe stays on loopback: GCS, client server, raylet, agents
    assert {name for _, name, _ in head_sockets} >= {"gcs_server", "raylet"}, head_sockets
    assert any(address.endswith(f":{port}") for address, _, _ in head_sockets)
    for address, name, _ in head_sockets:
        assert address.rsplit(":", 1)[0] in LOOPBACK_HOSTS, (address, name)
    genes = toy_genes(10, seed=11)
    with SerialBackend() as serial:
        serial.start(ToyProblem())
        expected = serial.evaluate(genes)
    for label in ("gcs", "client"):
        assert out[label]["cpus"] == 1.0  # the head's single CPU: no private Ray was started
        np.testing.assert_array_equal(np.array(out[label]["objectives"]), expected.objectives)
        np.testing.assert_array_equal(np.array(out[label]["genes"]), expected.genes)
        assert out[label + "_connected_after_close"] is False
    assert out["alive_after_close"] is True
