"""Deterministic toy problems shared by the backend tests (importable by spawned workers).

``ToyProblem`` evaluates each genome on its own with a few BLAS calls (a matrix-vector product
and a dot product) and returns refined genes, so a backend that reorders rows, splits batches
wrongly or evaluates under a different BLAS threading shows up as a mismatch. Its objectives
have a closed form (:func:`toy_reference`) computed independently in the tests.
"""

from __future__ import annotations

import os

import numpy as np

from evo.problem import EvaluationResult, GenomeLayout

N_GENES = 6
BITS = 8


def toy_matrix(n: int = N_GENES) -> np.ndarray:
    """The fixed symmetric positive definite matrix of the quadratic objective ``(n, n)``."""
    a = np.arange(1, n * n + 1, dtype=np.float64).reshape(n, n) / (n * n)
    return a @ a.T + np.eye(n)


def toy_reference(genes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Objectives ``(B, 2)`` and refined genes ``(B, n)`` by an independent plain-Python loop."""
    w = toy_matrix().tolist()
    objs, refined = [], []
    for row in np.asarray(genes).tolist():
        x = [v / 255.0 for v in row]
        f1 = sum((v - 0.3) ** 2 for v in x)
        f2 = sum(x[i] * w[i][j] * x[j] for i in range(len(x)) for j in range(len(x)))
        objs.append([f1, f2])
        refined.append([min(v + 1, 255) for v in row])
    return np.array(objs), np.array(refined, dtype=np.int64)


class ToyProblem:
    """Two objectives of ``n_genes`` 8-bit genes; raises for chosen genomes; may kill its worker.

    Args:
        raise_on_first_gene: genomes whose first gene equals this value raise ``ValueError``.
        kill_marker: path of a marker file; the first evaluation that manages to delete it ends its
            own process with ``os._exit(1)`` (a worker dying mid-task). Never set it in the driver.
    """

    objective_names = ("distance", "quadratic")

    def __init__(self, raise_on_first_gene: int | None = None, kill_marker: str | None = None):
        self.layout = GenomeLayout(N_GENES, BITS)
        self.matrix = toy_matrix()
        self.raise_on_first_gene = raise_on_first_gene
        self.kill_marker = kill_marker

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        if self.kill_marker is not None:
            try:
                os.remove(self.kill_marker)
            except FileNotFoundError:
                pass
            else:
                os._exit(1)
        objectives = np.empty((genes.shape[0], 2))
        for i, row in enumerate(genes):
            if self.raise_on_first_gene is not None and row[0] == self.raise_on_first_gene:
                raise ValueError(f"toy failure for first gene {row[0]}")
            x = row / 255.0
            objectives[i, 0] = np.dot(x - 0.3, x - 0.3)
            objectives[i, 1] = np.dot(x, self.matrix @ x)
        return EvaluationResult(objectives=objectives, genes=np.minimum(genes + 1, 255))


def toy_genes(n: int, seed: int = 0) -> np.ndarray:
    """``n`` random genomes ``(n, N_GENES)`` from a seeded generator."""
    return np.random.default_rng(seed).integers(0, 256, size=(n, N_GENES), dtype=np.int64)


class ThreadProbeProblem:
    """Reports, as each genome's reason, the thread count of every BLAS/OpenMP pool it sees.

    It imports SciPy's linear algebra lazily inside ``evaluate``: in a fresh worker process that
    loads SciPy's own OpenBLAS for the first time, in the middle of an evaluation.
    """

    objective_names = ("zero",)

    def __init__(self) -> None:
        self.layout = GenomeLayout(2, 4)

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        import scipy.linalg  # noqa: F401 - the lazy load is the point
        from threadpoolctl import threadpool_info

        seen = ",".join(str(pool["num_threads"]) for pool in threadpool_info())
        return EvaluationResult(np.zeros((genes.shape[0], 1)), reasons=[seen] * genes.shape[0])


def serial_result(problem, genes):
    """The serial backend's answer for ``genes`` (the reference every backend must match)."""
    from evo.backends.serial import SerialBackend

    with SerialBackend() as backend:
        backend.start(problem)
        return backend.evaluate(genes)


def assert_identical(a, b) -> None:
    """Two EvaluationResults are bit-identical (objectives, failures, reasons, refined genes)."""
    np.testing.assert_array_equal(a.objectives, b.objectives)
    np.testing.assert_array_equal(a.failed, b.failed)
    assert a.reasons == b.reasons
    if a.genes is None:
        assert b.genes is None
    else:
        np.testing.assert_array_equal(a.genes, b.genes)
