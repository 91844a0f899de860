"""The serial backend: evaluate in the calling process (the reference for every other backend)."""

from __future__ import annotations

import numpy as np

from evo.backends.base import evaluate_safely
from evo.problem import EvaluationResult, Problem


class SerialBackend:
    """Evaluate every batch in this process, in one call to ``problem.evaluate``."""

    name = "serial"

    def __init__(self, workers: int = 1, fail_fast: bool = False) -> None:
        self.workers = 1
        self.fail_fast = fail_fast
        self._problem: Problem | None = None

    def start(self, problem: Problem) -> None:
        self._problem = problem

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        if self._problem is None:
            raise RuntimeError("SerialBackend.evaluate called before start(problem)")
        return evaluate_safely(self._problem, genes, self.fail_fast)

    def close(self) -> None:
        self._problem = None

    def __enter__(self) -> SerialBackend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
