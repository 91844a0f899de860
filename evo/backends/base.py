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

import traceback
from typing import Protocol, runtime_checkable

import numpy as np

from evo.problem import EvaluationResult, Problem, check_result

__all__ = ["Backend", "EvaluationError", "evaluate_safely", "split_batches"]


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
            msg = (
                f"{type(batch_error).__name__}: {batch_error} (genome {genes[0].tolist()}); "
                + traceback.format_exc(limit=-1).strip().splitlines()[-1]
            )
            return _failed_result(problem, genes, msg)
    parts = [evaluate_safely(problem, genes[i : i + 1], fail_fast) for i in range(genes.shape[0])]
    has_genes = any(p.genes is not None for p in parts)
    if has_genes:
        for p, g in zip(parts, genes, strict=True):
            if p.genes is None:
                p.genes = g[None, :].copy()
    return EvaluationResult.concatenate(parts)
