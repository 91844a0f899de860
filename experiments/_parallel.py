"""Run whole tasks (sweep trial workers, ablation runs) serially, on local processes or on Ray.

This is task-level parallelism for the experiment commands; inside a task the GA evaluates
serially. With Ray and no address, a private local Ray is started (loopback only, dashboard off,
``workers`` CPUs) and shut down afterwards; with an address (``auto``, ``host:port``,
``ray://host:port``) the command connects to that cluster and leaves it running; a Ray already
initialised in this process is reused and left alone. Results come back in submission order.

Faults: a task whose worker process dies (killed, out of memory) is run again, up to
:data:`MAX_RETRIES` times, on both parallel backends (Ray retries the task; a broken process pool
is rebuilt and its unfinished tasks resubmitted), so tasks must be safe to run twice (the sweep's
trial tasks are: a re-run finds and re-evaluates its own trial). On an interrupt in the driver
the process-pool workers get SIGINT too, and the pool is shut down before the exception
propagates; a private Ray is shut down by :func:`ray_session`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

__all__ = ["MAX_RETRIES", "TASK_BACKENDS", "map_tasks", "one_blas_thread", "ray_session"]

TASK_BACKENDS = ("serial", "process", "ray")

#: Times a task whose worker process died is run again (Ray task retries, process-pool rebuilds).
MAX_RETRIES = 2


@contextlib.contextmanager
def ray_session(workers: int, address: str | None = None) -> Iterator[object]:
    """Ray, initialised for the duration of the block (see the module docstring)."""
    from evo.backends.ray import import_ray, init_ray

    ray = import_ray(loopback=address is None)
    started = False
    if not ray.is_initialized():
        init_ray(workers, address)
        started = True
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def one_blas_thread():
    """A context in which the BLAS and OpenMP pools run one thread: a task runs on one CPU
    (``workers`` tasks at a time), so more threads per task only contend (the grey-box GA's
    fold factorisations ran 30x slower in CPU time with the default pools on this 2-core
    machine under load)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1)


#: seconds interrupted pool workers get to finish recording before they are killed
INTERRUPT_GRACE_SECONDS = 10.0


def map_tasks(
    fn: Callable,
    calls: Sequence[tuple],
    backend: str = "serial",
    workers: int = 1,
    address: str | None = None,
    on_result: Callable[[int, object], None] | None = None,
) -> list:
    """``[fn(*args) for args in calls]``, run on ``backend`` with ``workers`` in parallel.

    ``on_result(index, result)`` is called as each task finishes (in completion order, for
    progress reports); the returned list is always in submission order.
    """
    if backend not in TASK_BACKENDS:
        raise ValueError(f"backend must be one of {list(TASK_BACKENDS)}; got {backend!r}")
    results: list = [None] * len(calls)

    def done(i: int, value: object) -> None:
        results[i] = value
        if on_result is not None:
            on_result(i, value)

    if backend == "serial" or (backend == "process" and workers == 1):
        for i, args in enumerate(calls):
            done(i, fn(*args))
        return results
    if backend == "process":
        _map_on_processes(fn, calls, workers, done)
        return results
    with ray_session(workers=workers, address=address) as ray:
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(fn)
        refs = [remote.remote(*args) for args in calls]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                done(index[ref], ray.get(ref))
    return results


def _map_on_processes(fn: Callable, calls: Sequence[tuple], workers: int, done) -> None:
    import multiprocessing as mp
    import os
    import signal
    import time
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    remaining = set(range(len(calls)))
    for attempt in range(MAX_RETRIES + 1):
        pool = ProcessPoolExecutor(
            workers,
            mp_context=mp.get_context("spawn"),
            initializer=_quiet_worker_interrupts,
            initargs=(os.getpid(),),
        )
        broken: BrokenProcessPool | None = None
        try:
            futures = {pool.submit(_call_in_worker, fn, calls[i]): i for i in sorted(remaining)}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    try:
                        value = f.result()
                    except BrokenProcessPool as err:  # a worker died: its tasks run again
                        broken = err
                        continue
                    remaining.discard(futures[f])
                    done(futures[f], value)
        except BaseException:
            # Interrupted in the driver: interrupt the workers as well (the sweep's trials then
            # record why they stopped), and do not wait for their tasks to finish.
            for child in mp.active_children():
                try:
                    os.kill(child.pid, signal.SIGINT)
                except (ProcessLookupError, TypeError):
                    pass
            # Give the interrupted tasks a moment to record why they stopped, then make sure no
            # worker is left: an idle worker that exits on SIGINT may die holding the call
            # queue's lock, and a waiting shutdown would then block forever on the others.
            deadline = time.monotonic() + INTERRUPT_GRACE_SECONDS
            for child in mp.active_children():
                child.join(max(0.0, deadline - time.monotonic()))
            for child in mp.active_children():
                child.kill()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        if not remaining:
            return
        if broken is None:  # pragma: no cover - every future either returned or broke
            raise RuntimeError(f"{len(remaining)} task(s) neither finished nor failed")
        if attempt == MAX_RETRIES:
            raise BrokenProcessPool(
                f"a worker process died {MAX_RETRIES + 1} times in a row; {len(remaining)} "
                f"task(s) did not finish"
            ) from broken


_TASK_RUNNING = False  # in a process-pool worker: is a task running right now?


def _quiet_worker_interrupts(driver: int) -> None:
    """Pool initializer: SIGINT interrupts a running task (it records why) and ends an idle worker
    silently (instead of a ``KeyboardInterrupt`` traceback from multiprocessing); the worker
    ends when its driver (pid ``driver``) dies (:func:`evo.backends.orphan.exit_with_parent`)."""
    import signal

    from evo.backends.orphan import exit_with_parent

    signal.signal(signal.SIGINT, _on_worker_interrupt)
    exit_with_parent(driver)


def _on_worker_interrupt(signum: int, _frame: object) -> None:
    import os

    if _TASK_RUNNING:
        raise KeyboardInterrupt
    os._exit(128 + signum)


def _call_in_worker(fn: Callable, args: tuple) -> object:
    global _TASK_RUNNING
    _TASK_RUNNING = True
    try:
        return fn(*args)
    finally:
        _TASK_RUNNING = False
