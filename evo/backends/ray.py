"""The Ray backend: a private local Ray by default, any Ray cluster by address.

* No address: a private local Ray is started (``address="local"``, listening on 127.0.0.1 only,
  dashboard off, quiet logs, as many CPUs as workers) and shut down by :meth:`RayBackend.close`.
* An address (``"auto"``, ``"host:port"``, ``"ray://host:port"``): the driver connects to that
  cluster and :meth:`RayBackend.close` only disconnects; the cluster keeps running.
* Ray already initialised in this process (by the user, or by a test fixture): it is reused and
  left as it was found.

The problem, with its training data, goes into the object store once per :meth:`RayBackend.start`
(``ray.put``); tasks receive its reference and each worker process deserialises it once and keeps
it. Each :meth:`RayBackend.evaluate` splits the genomes into ``workers * batches_per_worker``
contiguous batches, keeps at most ``workers`` of them in flight and reassembles the results by
batch index, so nothing depends on completion order and the result is bit-identical to
:class:`~evo.backends.serial.SerialBackend` (same per-batch evaluation, same pinned BLAS threads).

Faults: a worker process that dies mid-task is retried by Ray (``max_retries``); an exception
inside an evaluation is isolated per genome by :func:`~evo.backends.base.evaluate_safely` and is
never retried (it would raise again), or stops the run as
:class:`~evo.backends.base.EvaluationError` with ``fail_fast``.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
import threading
import warnings
from collections import OrderedDict
from typing import Any

import numpy as np

from evo.backends.base import (
    EvaluationError,
    check_genes,
    check_int_at_least,
    check_workers,
    evaluate_pinned,
    merge_batches,
    pinned_blas_threads,
    split_batches,
)
from evo.problem import EvaluationResult, Problem

__all__ = ["ClusterUnreachable", "RayBackend", "check_reachable", "import_ray", "init_ray"]

INSTALL_HINT = 'the "ray" backend needs Ray: pip install "ray[default]>=2.52"'

#: Ray on Linux advertises and binds the node's network address even when asked for 127.0.0.1;
#: with this variable at "0" (read when Ray is imported) it stays on the loopback interface.
#: Set only for a private local Ray, and only if Ray was not imported yet.
LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"

# Worker-process cache: object-ref hex -> problem, so a worker deserialises a problem once
# (a few entries, for backends of several runs sharing one cluster; least recently used first).
_WORKER_PROBLEMS: OrderedDict[str, Problem] = OrderedDict()
_WORKER_CACHE_SIZE = 4


def import_ray(loopback: bool = False) -> Any:
    """Import Ray, with an install hint if it is missing.

    Args:
        loopback: keep a Ray started by this process on 127.0.0.1 (effective only if Ray was
            not imported yet and the user has not set ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER``).
    """
    if loopback and "ray" not in sys.modules:
        os.environ.setdefault(LOOPBACK_ENV, "0")
        _loopback_in_this_process(os.environ[LOOPBACK_ENV] == "0")
    try:
        import ray
    except ImportError as err:
        raise ImportError(INSTALL_HINT) from err
    return ray


def init_ray(workers: int | None = None, address: str | None = None) -> Any:
    """Start a private local Ray (``address=None``) or connect to a cluster; returns ``ray``.

    The local Ray listens on loopback only, has no dashboard, logs warnings only and offers
    ``workers`` CPUs (2 when None). With an address (``"auto"``, ``"host:port"``,
    ``"ray://host:port"``) this process connects to that cluster. Call only when Ray is not
    initialised yet; whoever calls it owns the session and shuts it down.
    """
    ray = import_ray(loopback=address is None)
    sigterm = signal.getsignal(signal.SIGTERM)
    if address is None:
        # The child processes (GCS, raylet, agents, workers) read the loopback switch from their
        # environment when they start, so it is set here too, for a Ray imported earlier.
        os.environ.setdefault(LOOPBACK_ENV, "0")
        _loopback_in_this_process(os.environ[LOOPBACK_ENV] == "0")
        ray.init(
            address="local",
            num_cpus=workers if workers is not None else 2,
            include_dashboard=False,
            logging_level=logging.WARNING,
            log_to_driver=False,
            _node_ip_address="127.0.0.1",
        )
    else:
        check_reachable(address)
        try:
            ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        except (ConnectionError, RuntimeError, TimeoutError) as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[0]
            raise ClusterUnreachable(
                f"--ray-address {address}: cannot connect to the Ray cluster ({first})"
                + (_START_HINT if address == "auto" else "")
            ) from None
    _restore_sigterm_handler(sigterm)
    return ray


class ClusterUnreachable(ConnectionError):
    """No Ray cluster answers at the given address (a one-line message naming it)."""


#: Seconds a TCP connection to a cluster's address may take before it counts as unreachable.
CONNECT_TIMEOUT_SECONDS = 5.0

_START_HINT = (
    "; start one with `ray start --head` (see the README's cluster recipe), or give its host:port"
)


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT_SECONDS) -> None:
    """Fail fast when nothing listens at a cluster ``address`` (``host:port``, ``ray://...``).

    ``ray.init("host:port")`` retries a GCS that does not answer for minutes; a TCP connection
    tells in at most ``timeout`` seconds. ``"auto"`` is checked as ``RAY_ADDRESS`` when that is
    set; else Ray looks for a cluster on this machine and ``ray.init`` fails at once when there
    is none (note: "auto" takes any cluster running here, even another user's).

    Raises:
        ClusterUnreachable: the connection is refused, times out or the host is unknown.
    """
    shown = address
    if address == "auto":  # Ray takes RAY_ADDRESS first, then looks for a local cluster
        address = os.environ.get("RAY_ADDRESS", "")
        shown = f"auto (RAY_ADDRESS={address})"
    target = address.split("://", 1)[1] if "://" in address else address
    host, colon, port = target.rstrip("/").rpartition(":")
    if not colon or not port.isdigit():
        return
    host = host.strip("[]") or "127.0.0.1"
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except (OSError, OverflowError) as err:
        reason = getattr(err, "strerror", None) or str(err) or type(err).__name__
        raise ClusterUnreachable(
            f"--ray-address {shown}: nothing accepts connections at {host}:{port} ({reason}); "
            "is the cluster started (`ray start --head`) and the address its GCS port "
            "(6379 by default) or its Ray Client port (ray://, 10001)?"
        ) from None


def _loopback_in_this_process(loopback: bool) -> None:
    """Make an already imported Ray use the loopback node address too.

    Ray reads :data:`LOOPBACK_ENV` once, when it is imported, into
    ``ray._private.ray_constants.ENABLE_RAY_CLUSTER``; the driver then derives every address it
    gives the processes it starts (GCS, raylet, agents, workers) from it. If the user imported
    Ray before setting it, the constant is set here so a private Ray listens on loopback
    whichever module imported Ray first (checked by listening-socket tests; Ray has no public
    switch for this).
    """
    constants = sys.modules.get("ray._private.ray_constants")
    if loopback and constants is not None and getattr(constants, "ENABLE_RAY_CLUSTER", False):
        constants.ENABLE_RAY_CLUSTER = False


def _restore_sigterm_handler(handler: Any) -> None:
    """Put back the application's Python SIGTERM handler, replaced by ``ray.init``.

    A Ray driver installs a SIGTERM handler that exits at once (and its C++ core prints a
    stack dump); an application that handles SIGTERM itself (the experiment commands shut down
    cleanly on it, as on Ctrl-C) gets its handler back. Ray's handler is kept when the
    application had none.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    if callable(handler):
        signal.signal(signal.SIGTERM, handler)


def _evaluate_batch(problem_box: list, genes: np.ndarray, fail_fast: bool) -> EvaluationResult:
    """The remote task: evaluate one batch with the problem behind ``problem_box[0]``.

    The reference is boxed in a list so that Ray does not resolve it for every task; the
    worker fetches and deserialises it the first time it sees it.
    """
    import ray

    ref = problem_box[0]
    key = ref.hex()
    problem = _WORKER_PROBLEMS.get(key)
    if problem is None:
        try:
            with pinned_blas_threads():  # libraries its modules load start single-threaded
                problem = ray.get(ref)
        except Exception as err:  # noqa: BLE001 - re-raised with what to do about it
            raise RuntimeError(
                f"a Ray worker could not load the problem ({err}); its class and modules must be "
                "importable on every node (install the package there, or pass a runtime_env)"
            ) from err
        _WORKER_PROBLEMS[key] = problem
        while len(_WORKER_PROBLEMS) > _WORKER_CACHE_SIZE:
            _WORKER_PROBLEMS.popitem(last=False)
    _WORKER_PROBLEMS.move_to_end(key)
    return evaluate_pinned(problem, genes, fail_fast)


class RayBackend:
    """Evaluate batches as Ray tasks on a local or remote Ray cluster.

    Args:
        workers: tasks kept in flight at once (>= 1), and the CPUs of a private local Ray.
            None: the cluster's CPU count (a private local Ray then gets 2).
        address: None for a private local Ray; ``"auto"``, ``"host:port"`` or
            ``"ray://host:port"`` to connect to a running cluster (left running on close).
        fail_fast: raise :class:`~evo.backends.base.EvaluationError` on the first evaluation
            that raises instead of recording it as failed.
        batches_per_worker: contiguous batches per worker per :meth:`evaluate` call (>= 1).
        max_retries: times Ray re-runs a task whose worker process died (>= 0).

    Note:
        Starting a private local Ray keeps this process's Ray on the loopback interface (see
        :data:`LOOPBACK_ENV`); to use a remote cluster later in the same process, connect
        through the Ray client (``ray://host:port``).
    """

    name = "ray"

    def __init__(
        self,
        workers: int | None = 2,
        address: str | None = None,
        fail_fast: bool = False,
        batches_per_worker: int = 2,
        max_retries: int = 3,
    ) -> None:
        self.workers: int | None = None if workers is None else check_workers(workers, self.name)
        if address is not None and (not isinstance(address, str) or not address.strip()):
            raise ValueError(
                "The 'address' parameter of the ray backend must be None (a private local Ray), "
                f"'auto', 'host:port' or 'ray://host:port'; got {address!r}."
            )
        self.address = address
        self.fail_fast = bool(fail_fast)
        self.batches_per_worker = check_int_at_least(
            batches_per_worker, "batches_per_worker", self.name, 1
        )
        self.max_retries = check_int_at_least(max_retries, "max_retries", self.name, 0)
        self._ray: Any = None
        self._owns_ray = False  # True when this backend called ray.init (so close() shuts down)
        self._problem: Problem | None = None
        self._problem_ref: Any = None
        self._task: Any = None

    # -- connection -------------------------------------------------------------------------
    def _connect(self) -> None:
        ray = import_ray(loopback=self.address is None)
        self._ray = ray
        if ray.is_initialized():
            if self.address is not None:
                warnings.warn(
                    f"Ray is already initialised in this process; the ray backend uses that "
                    f"connection and ignores address={self.address!r}",
                    stacklevel=3,
                )
            self._owns_ray = False
        else:
            init_ray(self.workers, self.address)
            self._owns_ray = True
        if self.workers is None:
            self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._task = ray.remote(_evaluate_batch).options(
            num_cpus=1, max_retries=self.max_retries, retry_exceptions=False
        )

    def start(self, problem: Problem) -> None:
        """Connect (or start a local Ray) if needed and put ``problem`` in the object store once."""
        if self._ray is None or not self._ray.is_initialized():
            self._connect()
        self._problem = problem
        self._problem_ref = self._ray.put(problem)

    # -- evaluation -------------------------------------------------------------------------
    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate ``genes`` ``(B, n_genes)`` as Ray tasks; returns B results in the same order.

        Raises:
            EvaluationError: an evaluation raised and ``fail_fast`` is set.
            ray.exceptions.WorkerCrashedError: a task's worker died more than ``max_retries`` times.
        """
        if self._problem_ref is None or self._problem is None:
            raise RuntimeError("RayBackend.evaluate called before start(problem)")
        genes = check_genes(genes, self.name)
        assert self.workers is not None
        slices = split_batches(genes.shape[0], self.workers * self.batches_per_worker)
        if not slices:  # an empty batch: let the problem say what an empty result looks like
            return evaluate_pinned(self._problem, genes, self.fail_fast)
        ray = self._ray
        box = [self._problem_ref]
        pending: dict[Any, int] = {}
        parts: list[EvaluationResult | None] = [None] * len(slices)
        next_batch = 0
        try:
            while next_batch < len(slices) or pending:
                while next_batch < len(slices) and len(pending) < self.workers:
                    ref = self._task.remote(box, genes[slices[next_batch]], self.fail_fast)
                    pending[ref] = next_batch
                    next_batch += 1
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    parts[pending.pop(ref)] = ray.get(ref)
        except ray.exceptions.RayTaskError as err:
            # The other in-flight tasks are left to finish: ray.cancel racing a completing task
            # can crash the driver (Ray 2.61 "Tried to complete task that was not pending").
            if isinstance(err.cause, EvaluationError):
                raise EvaluationError(str(err.cause)) from err
            raise
        return merge_batches(parts, genes, slices)  # type: ignore[arg-type]

    # -- shutdown ---------------------------------------------------------------------------
    def close(self) -> None:
        """Release the problem; shut down (or disconnect from) Ray only if this backend started it."""
        self._problem = None
        self._problem_ref = None
        self._task = None
        if self._ray is not None and self._owns_ray and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns_ray = False
        self._ray = None

    def __enter__(self) -> RayBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"RayBackend(workers={self.workers}, address={self.address!r}, "
            f"fail_fast={self.fail_fast}, batches_per_worker={self.batches_per_worker}, "
            f"max_retries={self.max_retries})"
        )
