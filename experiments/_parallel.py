"""Run whole tasks (sweep trial workers, ablation runs) serially, on local processes or on Ray.

This is task-level parallelism for the experiment commands; inside a task the GA evaluates
serially. With Ray and no address, a private local Ray is started (loopback only, dashboard off,
``workers`` CPUs) and shut down afterwards; with an address (``auto``, ``host:port``,
``ray://host:port``) the command connects to that cluster and leaves it running; a Ray already
initialised in this process is reused and left alone. Results come back in submission order.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

__all__ = ["TASK_BACKENDS", "map_tasks", "ray_session"]

TASK_BACKENDS = ("serial", "process", "ray")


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
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(fn, *args): i for i, args in enumerate(calls)}
            for f in as_completed(futures):
                done(futures[f], f.result())
        return results
    with ray_session(workers=workers, address=address) as ray:
        remote = ray.remote(num_cpus=1, max_retries=2)(fn)
        refs = [remote.remote(*args) for args in calls]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                done(index[ref], ray.get(ref))
    return results
