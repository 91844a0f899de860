"""A local process-pool backend: one machine, several cores, no cluster needed.

The problem (with its training data) is pickled once per :meth:`ProcessBackend.start` and
unpickled once in each worker process, through the pool initializer, never once per task. Each call to :meth:`ProcessBackend.evaluate` splits the batch
into a few contiguous slices per worker (:func:`~evo.backends.base.split_batches`), evaluates them
with the BLAS threads pinned as in the driver and reassembles the results in submission order, so
the output is bit-identical to :class:`~evo.backends.serial.SerialBackend` whatever the number of
workers or the completion order.

Faults: an exception inside an evaluation is isolated per genome by
:func:`~evo.backends.base.evaluate_safely` (or raised as
:class:`~evo.backends.base.EvaluationError` with ``fail_fast``); a worker process that dies
(segfault, ``os._exit``, out-of-memory kill) breaks the pool, which is rebuilt and the unfinished
batches resubmitted, up to ``max_retries`` times per call.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from evo.backends.base import (
    check_genes,
    check_int_at_least,
    check_workers,
    evaluate_pinned,
    merge_batches,
    pinned_blas_threads,
    split_batches,
)
from evo.backends.orphan import exit_with_parent
from evo.problem import EvaluationResult, Problem

__all__ = ["ProcessBackend"]

#: Start methods that do not fork a (possibly multi-threaded) driver.
START_METHODS = ("spawn", "forkserver")

# Worker-process state, set once by the pool initializer.
_WORKER_PROBLEM: Problem | None = None
_WORKER_FAIL_FAST = False
_WORKER_LOAD_ERROR = ""


def _init_worker(problem_bytes: bytes, fail_fast: bool, driver: int | None) -> None:
    """Unpickle the problem once per worker (BLAS pinned while its modules load); the worker
    ends when its driver (pid ``driver``, None under ``forkserver``) dies
    (:func:`~evo.backends.orphan.exit_with_parent`)."""
    global _WORKER_PROBLEM, _WORKER_FAIL_FAST, _WORKER_LOAD_ERROR
    exit_with_parent(driver)
    _WORKER_FAIL_FAST = fail_fast
    try:
        with pinned_blas_threads():
            _WORKER_PROBLEM = pickle.loads(problem_bytes)
    except Exception as err:  # noqa: BLE001 - reported by every task of this worker
        _WORKER_LOAD_ERROR = f"{type(err).__name__}: {err}"


def _evaluate_in_worker(genes: np.ndarray) -> EvaluationResult:
    if _WORKER_PROBLEM is None:
        raise RuntimeError(
            f"a process worker could not load the problem ({_WORKER_LOAD_ERROR}); its class "
            "and modules must be importable in a fresh Python process (a module on the path, "
            "not an interactive session's __main__)"
        )
    return evaluate_pinned(_WORKER_PROBLEM, genes, _WORKER_FAIL_FAST)


class ProcessBackend:
    """Evaluate batches on a pool of local worker processes.

    Args:
        workers: number of worker processes (>= 1).
        fail_fast: raise :class:`~evo.backends.base.EvaluationError` on the first evaluation
            that raises instead of recording it as failed.
        batches_per_worker: contiguous batches per worker per :meth:`evaluate` call (>= 1);
            more batches balance uneven evaluation costs, fewer cut the per-task overhead.
        max_retries: how many times one :meth:`evaluate` call rebuilds a broken pool (a worker
            process died) and resubmits the unfinished batches before giving up (>= 0).
        start_method: ``"spawn"`` or ``"forkserver"``; never ``"fork"``, which is unsafe in a
            driver that runs threads (Ray, BLAS).
    """

    name = "process"

    def __init__(
        self,
        workers: int = 2,
        fail_fast: bool = False,
        batches_per_worker: int = 2,
        max_retries: int = 3,
        start_method: str = "spawn",
    ) -> None:
        self.workers = check_workers(workers, self.name)
        self.batches_per_worker = check_int_at_least(
            batches_per_worker, "batches_per_worker", self.name, 1
        )
        self.max_retries = check_int_at_least(max_retries, "max_retries", self.name, 0)
        if start_method not in START_METHODS:
            raise ValueError(
                f"The 'start_method' parameter of the process backend must be one of "
                f"{list(START_METHODS)}; got {start_method!r}."
            )
        self.fail_fast = bool(fail_fast)
        self.start_method = start_method
        self.restarts = 0  # pools rebuilt after a worker died, over the backend's lifetime
        self._problem: Problem | None = None
        self._problem_bytes = b""
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(self.start_method),
            initializer=_init_worker,
            # spawn: the driver is each worker's parent; forkserver: the fork server is
            initargs=(
                self._problem_bytes,
                self.fail_fast,
                os.getpid() if self.start_method == "spawn" else None,
            ),
        )

    def start(self, problem: Problem) -> None:
        """Pickle ``problem`` once and start the worker processes, each unpickling it once.

        Raises:
            ValueError: the problem cannot be pickled.
        """
        self.close()
        try:
            problem_bytes = pickle.dumps(problem, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as err:  # noqa: BLE001 - pickling raises many types
            raise ValueError(
                f"the process backend sends the problem to its workers by pickling, but "
                f"{type(problem).__name__} cannot be pickled: {type(err).__name__}: {err}"
            ) from err
        self._problem = problem
        self._problem_bytes = problem_bytes
        self._pool = self._new_pool()

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate ``genes`` ``(B, n_genes)`` on the pool; returns B results in the same order.

        Raises:
            EvaluationError: an evaluation raised and ``fail_fast`` is set.
            BrokenProcessPool: workers kept dying after ``max_retries`` pool rebuilds.
        """
        if self._pool is None or self._problem is None:
            raise RuntimeError("ProcessBackend.evaluate called before start(problem)")
        genes = check_genes(genes, self.name)
        slices = split_batches(genes.shape[0], self.workers * self.batches_per_worker)
        if not slices:  # an empty batch: let the problem say what an empty result looks like
            return evaluate_pinned(self._problem, genes, self.fail_fast)
        parts: list[EvaluationResult | None] = [None] * len(slices)
        for attempt in range(self.max_retries + 1):
            broken: BrokenProcessPool | None = None
            futures: dict[int, Future] = {}
            try:  # a pool whose idle worker was killed between calls breaks at submission
                for i, part in enumerate(parts):
                    if part is None:
                        futures[i] = self._pool.submit(_evaluate_in_worker, genes[slices[i]])
            except BrokenProcessPool as err:
                broken = err
            for i, fut in futures.items():
                try:
                    parts[i] = fut.result()
                except BrokenProcessPool as err:
                    broken = err
            if broken is None:
                break
            if attempt == self.max_retries:  # (the next evaluate rebuilds the broken pool)
                raise BrokenProcessPool(
                    f"process backend: a worker process died during evaluation "
                    f"{self.max_retries + 1} times in a row (max_retries={self.max_retries}); "
                    "giving up"
                ) from broken
            # A worker died: every unfinished future of this pool is lost. Rebuild and resubmit.
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = self._new_pool()
            self.restarts += 1
        return merge_batches(parts, genes, slices)  # type: ignore[arg-type]

    def close(self) -> None:
        """Stop the worker processes; the backend may be started again."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None
        self._problem = None
        self._problem_bytes = b""

    def __enter__(self) -> ProcessBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"ProcessBackend(workers={self.workers}, fail_fast={self.fail_fast}, "
            f"batches_per_worker={self.batches_per_worker}, max_retries={self.max_retries}, "
            f"start_method={self.start_method!r})"
        )
