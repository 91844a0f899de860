"""The evaluation-backend contract.

A backend evaluates batches of genomes of one problem. It receives the problem once
(``start``), so that large training data travels to workers a single time, then answers
``evaluate(genes)`` calls with an :class:`~evo.problem.EvaluationResult` whose rows are in the
order of ``genes``, whatever order the workers finished in. Because a problem's evaluation is
deterministic and row-independent, every backend gives identical results for the same genes.

Exceptions raised inside a problem's ``evaluate`` are isolated per genome by
:func:`evaluate_safely`: the offending genomes are recorded as failed (NaN objectives, the error
and the genome in ``reasons``) and the run goes on, unless ``fail_fast`` is set.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Protocol, runtime_checkable

import numpy as np
from threadpoolctl import ThreadpoolController

from evo.backends.allocator import retain_freed_memory
from evo.problem import EvaluationResult, Problem, check_result

__all__ = [
    "BLAS_THREADS",
    "THREAD_ENV_VARS",
    "Backend",
    "EvaluationError",
    "check_genes",
    "check_int_at_least",
    "check_workers",
    "evaluate_pinned",
    "evaluate_safely",
    "merge_batches",
    "pinned_blas_threads",
    "split_batches",
]

#: Number of BLAS / OpenMP threads every evaluation runs with, in the driver and in the workers.
BLAS_THREADS = 1


class EvaluationError(RuntimeError):
    """An evaluation raised and the user asked to fail fast."""


@runtime_checkable
class Backend(Protocol):
    """Evaluate batches of genomes of one problem; usable as a context manager."""

    name: str
    workers: int

    def start(self, problem: Problem) -> None:
        """Make ``problem`` available to the workers (once per run)."""

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate ``genes`` (B, n_genes) and return B results in the same order."""

    def close(self) -> None:
        """Release workers; a backend may be started again afterwards."""


def split_batches(n: int, n_batches: int) -> list[slice]:
    """Split ``range(n)`` into at most ``n_batches`` contiguous, nearly equal slices."""
    n_batches = max(1, min(int(n_batches), n))
    edges = np.linspace(0, n, n_batches + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def _failed_result(problem: Problem, genes: np.ndarray, reason: str) -> EvaluationResult:
    m = len(problem.objective_names)
    n = genes.shape[0]
    return EvaluationResult(
        objectives=np.full((n, m), np.nan),
        genes=None,
        failed=np.ones(n, dtype=bool),
        reasons=[reason] * n,
    )


def evaluate_safely(
    problem: Problem, genes: np.ndarray, fail_fast: bool = False
) -> EvaluationResult:
    """Evaluate a batch; if it raises, evaluate genome by genome to isolate the culprits.

    A genome whose evaluation raises gets NaN objectives, ``failed=True`` and a reason naming the
    exception and the genome. Refined genes of failed rows are the input genes unchanged.
    """
    genes = np.asarray(genes, dtype=np.int64)
    try:
        return check_result(problem.evaluate(genes), genes.shape[0], problem)
    except Exception as batch_error:  # noqa: BLE001 - isolating user code errors is the point
        if fail_fast:
            raise EvaluationError(
                f"evaluation of a batch of {genes.shape[0]} genomes raised "
                f"{type(batch_error).__name__}: {batch_error}"
            ) from batch_error
        if genes.shape[0] == 1:
            where = traceback.extract_tb(batch_error.__traceback__)[-1]
            msg = (
                f"{type(batch_error).__name__}: {batch_error} (genome {genes[0].tolist()}; "
                f"raised in {where.name} at {os.path.basename(where.filename)}:{where.lineno})"
            )
            return _failed_result(problem, genes, msg)
    n = genes.shape[0]
    parts = [evaluate_safely(problem, genes[i : i + 1], fail_fast) for i in range(n)]
    return merge_batches(parts, genes, [slice(i, i + 1) for i in range(n)])


#: Environment variables read by BLAS / OpenMP runtimes when they are loaded.
THREAD_ENV_VARS = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


_POOLS: tuple[tuple[int, int], ThreadpoolController] | None = None


def _loaded_thread_pools() -> ThreadpoolController:
    """The thread pools of the loaded libraries, scanned again only when they may have changed.

    A BLAS or OpenMP library comes with the import of an extension module (numpy, scipy, a
    user's problem), so the scan is keyed by the process id and the number of imported modules;
    one loaded by an evaluation itself starts with the pinned environment variables anyway.
    """
    global _POOLS
    key = (os.getpid(), len(sys.modules))
    if _POOLS is None or _POOLS[0] != key:
        _POOLS = (key, ThreadpoolController())
    return _POOLS[1]


@contextmanager
def pinned_blas_threads(n_threads: int = BLAS_THREADS) -> Iterator[None]:
    """Run the block with every BLAS and OpenMP thread pool limited to ``n_threads``.

    Every backend evaluates inside this context, in the driver as in its workers, so a
    multi-threaded BLAS reduction can never make floating point depend on where (or next to
    what) an evaluation ran. Pools already loaded are limited with threadpoolctl; for the
    duration of the block the thread-count environment variables (:data:`THREAD_ENV_VARS`) are
    set too, so a library the evaluation loads for the first time starts with ``n_threads``
    threads (and keeps them). The scan of the loaded libraries (0.5-2 ms, threadpoolctl reads
    the process's mappings) is done again only when a module was imported since the last one
    (:func:`_loaded_thread_pools`), so a batch pays about 30 us.
    """
    value = str(int(n_threads))
    saved = {name: os.environ.get(name) for name in THREAD_ENV_VARS}
    os.environ.update({name: value for name in THREAD_ENV_VARS})
    try:
        with _loaded_thread_pools().limit(limits=int(n_threads)):
            yield
    finally:
        for name, old in saved.items():
            if old is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = old


def evaluate_pinned(
    problem: Problem, genes: np.ndarray, fail_fast: bool = False
) -> EvaluationResult:
    """:func:`evaluate_safely` with the BLAS threads pinned: what every backend runs per batch
    (the first call in a process also keeps freed memory for reuse:
    :func:`~evo.backends.allocator.retain_freed_memory`)."""
    retain_freed_memory()
    with pinned_blas_threads():
        return evaluate_safely(problem, genes, fail_fast)


def merge_batches(
    parts: Sequence[EvaluationResult], genes: np.ndarray, slices: Sequence[slice]
) -> EvaluationResult:
    """Reassemble the results of contiguous batches ``genes[s]`` into one result in input order.

    A batch in which every genome failed carries no refined genes; when other batches do, its
    rows get the input genes unchanged, exactly as :func:`evaluate_safely` does for the failed
    rows of a single batch, so a split run equals the unsplit one.

    Args:
        parts: one result per slice, in the order of ``slices``.
        genes: ``(B, n_genes)`` the genomes that were evaluated.
        slices: contiguous slices covering ``range(B)`` in order (from :func:`split_batches`).
    """
    if len(parts) != len(slices):
        raise ValueError(f"got {len(parts)} batch results for {len(slices)} batches")
    if len(parts) == 1:
        return parts[0]
    if any(p.genes is not None for p in parts):
        for p, s in zip(parts, slices, strict=True):
            if p.genes is None:
                p.genes = np.array(genes[s], dtype=np.int64)
    return EvaluationResult.concatenate(list(parts))


def check_int_at_least(value: object, name: str, backend: str, minimum: int) -> int:
    """Validate an integer parameter ``name`` of a backend: ``value >= minimum``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(
            f"The '{name}' parameter of the {backend} backend must be an integer >= {minimum}; "
            f"got {value!r}."
        )
    return int(value)


def check_workers(workers: object, backend: str) -> int:
    """Validate a worker count: an integer >= 1."""
    return check_int_at_least(workers, "workers", backend, 1)


def check_genes(genes: np.ndarray, backend: str) -> np.ndarray:
    """Validate a batch handed to ``evaluate``: a 2-D integer array ``(B, n_genes)``."""
    arr = np.asarray(genes)
    if arr.ndim != 2 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise ValueError(
            f"{backend} backend: expected genes with shape (batch_size, n_genes) and an integer "
            f"dtype, but got shape {arr.shape} and dtype {arr.dtype}."
        )
    return arr.astype(np.int64, copy=False)
