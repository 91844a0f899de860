"""The Problem protocol: what the engine needs from a user's problem.

A problem declares its genome layout (``n_genes`` integer genes of ``bits`` bits each, Gray-coded
on the chromosome) and evaluates a batch of decoded integer genes to objective values, all
minimised. It may also return refined genes (a local search done inside the evaluation), which the
engine writes back into the chromosome (Lamarckian) or only uses for fitness (Baldwinian).

Evaluation must be deterministic given the genes: the engine caches results by genome and the
backends may evaluate any genome in any process.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from evo.constraints import check_violation

__all__ = ["GenomeLayout", "EvaluationResult", "Problem", "check_result"]


@dataclass(frozen=True)
class GenomeLayout:
    """``n_genes`` unsigned integer genes of ``bits`` bits each (chromosome length n_genes * bits)."""

    n_genes: int
    bits: int

    def __post_init__(self) -> None:
        if not isinstance(self.n_genes, int | np.integer) or self.n_genes < 1:
            raise ValueError(f"n_genes must be an integer >= 1; got {self.n_genes!r}")
        if not isinstance(self.bits, int | np.integer) or not 1 <= self.bits <= 62:
            raise ValueError(f"bits must be an integer in [1, 62]; got {self.bits!r}")

    @property
    def length(self) -> int:
        """Number of bits of one chromosome."""
        return int(self.n_genes * self.bits)

    @property
    def max_value(self) -> int:
        """Largest value one gene can take (2**bits - 1)."""
        return (1 << int(self.bits)) - 1


@dataclass
class EvaluationResult:
    """The outcome of evaluating a batch of B genomes.

    objectives : (B, M) float64, all minimised. A failed evaluation has NaN objectives (it then
        ranks worst and can never become the best); the engine treats an infinite objective
        (an overflow) as a failure too.
    genes : (B, n_genes) int64 refined genes for write-back, or None when the problem does no
        local refinement.
    failed : (B,) bool, True where the evaluation failed (an exception, or a problem-declared failure).
    reasons : B strings ("" when fine): why an evaluation failed or was degenerate.
    violation : (B,) float64 constraint violations, or None for a problem without constraints.
        0 means feasible, a positive value infeasible by that much (typically the sum of the
        normalised amounts by which the constraints are exceeded), NaN a failed evaluation.
        The engine ranks by feasibility first (:mod:`evo.constraints`, Deb 2000).
    """

    objectives: np.ndarray
    genes: np.ndarray | None = None
    failed: np.ndarray | None = None
    reasons: list[str] | None = None
    violation: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.objectives = np.asarray(self.objectives, dtype=np.float64)
        if self.objectives.ndim != 2:
            raise ValueError(
                f"objectives must have shape (batch_size, n_objectives); got shape {self.objectives.shape}"
            )
        b = self.objectives.shape[0]
        if self.failed is None:
            self.failed = np.zeros(b, dtype=bool)
        else:
            self.failed = np.asarray(self.failed, dtype=bool)
        if self.reasons is None:
            self.reasons = [""] * b
        if self.genes is not None:
            self.genes = np.asarray(self.genes, dtype=np.int64)
        if self.violation is not None:
            self.violation = np.asarray(self.violation, dtype=np.float64)

    def __len__(self) -> int:
        return self.objectives.shape[0]

    @staticmethod
    def concatenate(parts: list[EvaluationResult]) -> EvaluationResult:
        """Join results of consecutive batches, in order."""
        if not parts:
            raise ValueError("cannot concatenate an empty list of results")
        genes = None
        if all(p.genes is not None for p in parts):
            genes = np.concatenate([p.genes for p in parts])
        elif any(p.genes is not None for p in parts):
            raise ValueError("either every batch or none returns refined genes")
        violation = None
        if any(p.violation is not None for p in parts):
            # a batch without violations (e.g. a failed one built by a backend) is feasible
            violation = np.concatenate(
                [np.zeros(len(p)) if p.violation is None else p.violation for p in parts]
            )
        return EvaluationResult(
            objectives=np.concatenate([p.objectives for p in parts]),
            genes=genes,
            failed=np.concatenate([p.failed for p in parts]),
            reasons=[r for p in parts for r in p.reasons],
            violation=violation,
        )


@runtime_checkable
class Problem(Protocol):
    """A multi-objective minimisation problem over integer genes.

    Attributes
    ----------
    layout : GenomeLayout
    objective_names : tuple of str, one per objective (M = len(objective_names)).

    Methods
    -------
    evaluate(genes) : genes is an int64 array (B, n_genes) with values in [0, 2**bits); returns an
        EvaluationResult with B rows. It must be deterministic and must not depend on B or on the
        other rows of the batch (backends split batches freely).

    The result may carry a constraint violation per genome (``EvaluationResult.violation``);
    the engine then ranks feasible genomes first (:mod:`evo.constraints`).

    Optional:
    fingerprint() : JSON-able values (typically a dict) that identify what the problem
        evaluates beyond its type: a digest of its data, its options. The engine records it in
        every checkpoint and refuses to resume one whose fingerprint differs, naming the fields
        (``CheckpointMismatchError``), so a run is never continued on other data or options.
        A problem without it is identified by its type, layout and objective names only.
    describe_fingerprint_difference(option, stored, now) : a user's words for a differing
        fingerprint field (``CheckpointMismatchError.explain``), or None for the default
        ``problem option X: ... in the checkpoint, ... now``.
    """

    layout: GenomeLayout
    objective_names: tuple[str, ...]

    def evaluate(self, genes: np.ndarray) -> EvaluationResult: ...


def check_result(result: EvaluationResult, n: int, problem: Problem) -> EvaluationResult:
    """Validate a problem's answer for a batch of ``n`` genomes, naming what is wrong."""
    m = len(problem.objective_names)
    if result.objectives.shape != (n, m):
        raise ValueError(
            f"{type(problem).__name__}.evaluate returned objectives of shape "
            f"{result.objectives.shape}; expected ({n}, {m})"
        )
    if result.failed.shape != (n,) or len(result.reasons) != n:
        raise ValueError(
            f"{type(problem).__name__}.evaluate returned {result.failed.shape[0]} failure flags "
            f"and {len(result.reasons)} reasons for {n} genomes"
        )
    if result.genes is not None:
        g = result.genes
        if g.shape != (n, problem.layout.n_genes):
            raise ValueError(
                f"{type(problem).__name__}.evaluate returned refined genes of shape {g.shape}; "
                f"expected ({n}, {problem.layout.n_genes})"
            )
        if g.size and (g.min() < 0 or g.max() > problem.layout.max_value):
            raise ValueError(
                f"{type(problem).__name__}.evaluate returned refined genes outside "
                f"[0, {problem.layout.max_value}] (got values in [{g.min()}, {g.max()}])"
            )
    if result.violation is not None:
        result.violation = check_violation(
            result.violation, n, f"{type(problem).__name__}.evaluate"
        )
    return result
