"""Any pymoo ``Problem`` as an engine problem: bounds, objectives and constraints.

:class:`PymooProblem` wraps a pymoo problem (an object with ``n_var``, ``n_obj``, ``xl``,
``xu``, ``n_ieq_constr``, ``n_eq_constr`` and ``evaluate``, the interface of pymoo 0.6's
``pymoo.core.problem.Problem``). Each decision variable is one Gray-coded gene of ``bits``
bits, decoded linearly onto its bounds,

    x_i = xl_i + (xu_i - xl_i) * gene_i / (2**bits - 1),

so both bounds are reachable. The objectives ``F`` are minimised as pymoo minimises them, and
the constraints become the engine's ``violation`` (:mod:`evo.constraints`) by pymoo's own
default rule (``pymoo.core.individual.calc_cv``): for inequality constraints ``G <= 0`` and
equality constraints ``H = 0``,

    violation = sum_k max(0, G_k) + sum_k max(0, |H_k| - eq_tolerance),

``eq_tolerance`` being pymoo's ``1e-4`` by default. A problem without constraints reports no
violation at all (so it runs bit-identically to an unconstrained problem).

The wrapper itself only calls the pymoo object it is given, so it never imports pymoo;
:func:`pymoo_problem` builds one of pymoo's named test problems and needs pymoo installed (the
``bench`` extra: ``pip install 'fuzzygenetic[bench]'``).
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from evo.messages import shown
from evo.problem import EvaluationResult, GenomeLayout
from problems.benchmarks.base import check_positive_int

__all__ = ["PymooProblem", "pymoo_problem", "import_pymoo", "PYMOO_INSTALL_HINT"]

#: How to get pymoo, quoted by every error that needs it.
PYMOO_INSTALL_HINT = "install it with: pip install 'fuzzygenetic[bench]' (or pip install pymoo)"


def import_pymoo(module: str = "pymoo") -> Any:
    """Import ``module`` of pymoo, or an ImportError saying how to install pymoo."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{module} could not be imported ({exc}); {PYMOO_INSTALL_HINT}") from None


def _bounds(problem: Any, name: str, n_var: int) -> np.ndarray:
    value = getattr(problem, name, None)
    try:
        b = np.broadcast_to(np.asarray(value, dtype=np.float64), (n_var,)).copy()
    except (TypeError, ValueError):
        raise ValueError(
            f"PymooProblem: the pymoo problem's {name} must be {n_var} finite bounds; got "
            f"{shown(value)}"
        ) from None
    if not np.all(np.isfinite(b)):
        raise ValueError(
            f"PymooProblem: the pymoo problem's {name} must be {n_var} finite bounds (each "
            f"variable becomes a gene on [xl, xu]); got {shown(value)}"
        )
    b.flags.writeable = False
    return b


class PymooProblem:
    """A pymoo problem on Gray-coded genes, its constraints as the engine's violation.

    Args:
        problem: a pymoo ``Problem`` instance (or anything with its attributes, see the module
            docstring); evaluated on decoded real vectors ``(B, n_var)``.
        bits: bits per gene (default 16: a grid of 65,536 values per variable).
        eq_tolerance: how far ``|H_k|`` may exceed 0 before an equality constraint counts as
            violated (default pymoo's 1e-4).

    Raises:
        ValueError: the problem has no finite bounds, no objectives, or ``xl > xu``; ``bits``
            or ``eq_tolerance`` out of range (the message names the field and the value).
    """

    def __init__(self, problem: Any, *, bits: int = 16, eq_tolerance: float = 1e-4) -> None:
        for attr in ("n_var", "n_obj", "evaluate"):
            if not hasattr(problem, attr):
                raise TypeError(
                    f"PymooProblem: {type(problem).__name__} has no {attr!r}; expected a pymoo "
                    "Problem instance"
                )
        n_var = check_positive_int("PymooProblem", "problem.n_var", problem.n_var, 1)
        n_obj = check_positive_int("PymooProblem", "problem.n_obj", problem.n_obj, 1)
        if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 1 <= bits <= 62:
            raise ValueError(f"PymooProblem: bits must be an integer in [1, 62]; got {shown(bits)}")
        if (
            isinstance(eq_tolerance, bool)
            or not isinstance(eq_tolerance, int | float)
            or not 0 <= eq_tolerance < np.inf
        ):
            raise ValueError(
                f"PymooProblem: eq_tolerance must be a finite float >= 0; got {shown(eq_tolerance)}"
            )
        self.problem = problem
        self.xl = _bounds(problem, "xl", n_var)
        self.xu = _bounds(problem, "xu", n_var)
        if np.any(self.xl > self.xu):
            j = int(np.flatnonzero(self.xl > self.xu)[0])
            raise ValueError(
                f"PymooProblem: the pymoo problem's xl[{j}] = {self.xl[j]} exceeds xu[{j}] = "
                f"{self.xu[j]}"
            )
        self.n_ieq_constr = int(getattr(problem, "n_ieq_constr", 0) or 0)
        self.n_eq_constr = int(getattr(problem, "n_eq_constr", 0) or 0)
        self.eq_tolerance = float(eq_tolerance)
        self.layout = GenomeLayout(n_genes=n_var, bits=int(bits))
        self.objective_names = tuple(f"f{j + 1}" for j in range(n_obj))

    @property
    def n_objectives(self) -> int:
        """Number of objectives M."""
        return len(self.objective_names)

    @property
    def constrained(self) -> bool:
        """Whether the pymoo problem declares any constraint."""
        return self.n_ieq_constr + self.n_eq_constr > 0

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """Decision variables ``(B, n_var)`` on ``[xl, xu]`` of integer genes ``(B, n_var)``."""
        g = np.asarray(genes)
        if g.ndim != 2 or g.shape[1] != self.layout.n_genes:
            raise ValueError(
                f"PymooProblem.evaluate: genes must have shape (batch_size, "
                f"{self.layout.n_genes}); got shape {g.shape}"
            )
        return self.xl + (self.xu - self.xl) * (g / float(self.layout.max_value))

    def evaluate_x(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(objectives (B, M), violation (B,) or None)`` of real vectors ``x`` ``(B, n_var)``."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        wanted = ["F"]
        if self.n_ieq_constr:
            wanted.append("G")
        if self.n_eq_constr:
            wanted.append("H")
        out = self.problem.evaluate(x, return_values_of=wanted, return_as_dictionary=True)
        objectives = np.asarray(out["F"], dtype=np.float64).reshape(len(x), self.n_objectives)
        if not self.constrained:
            return objectives, None
        violation = np.zeros(len(x))
        if self.n_ieq_constr:
            g = np.asarray(out["G"], dtype=np.float64).reshape(len(x), -1)
            violation += np.maximum(g, 0.0).sum(axis=1)
        if self.n_eq_constr:
            h = np.asarray(out["H"], dtype=np.float64).reshape(len(x), -1)
            violation += np.maximum(np.abs(h) - self.eq_tolerance, 0.0).sum(axis=1)
        return objectives, violation

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Objectives ``(B, M)`` and, for a constrained problem, violations ``(B,)`` of genes."""
        objectives, violation = self.evaluate_x(self.decode(genes))
        return EvaluationResult(objectives=objectives, violation=violation)

    def fingerprint(self) -> dict:
        """What a checkpoint must match: the pymoo class, its sizes, bounds and the gene bits."""
        return {
            "pymoo_problem": f"{type(self.problem).__module__}.{type(self.problem).__qualname__}",
            "n_obj": self.n_objectives,
            "n_ieq_constr": self.n_ieq_constr,
            "n_eq_constr": self.n_eq_constr,
            "xl": self.xl.tolist(),
            "xu": self.xu.tolist(),
            "eq_tolerance": self.eq_tolerance,
        }

    def __repr__(self) -> str:
        return (
            f"PymooProblem({type(self.problem).__name__}, n_var={self.layout.n_genes}, "
            f"n_obj={self.n_objectives}, bits={self.layout.bits})"
        )


def pymoo_problem(name: str, *, bits: int = 16, **options: Any) -> PymooProblem:
    """pymoo's named test problem ``name`` (``pymoo.problems.get_problem``) as a PymooProblem.

    Args:
        name: a pymoo problem name (``"zdt1"``, ``"dtlz2"``, ``"osy"``, ``"c2dtlz2"``, ...).
        bits: bits per gene.
        **options: pymoo's options of that problem (``n_var``, ``n_obj``, ...).

    Raises:
        ImportError: pymoo is not installed (with the install hint).
        ValueError: pymoo does not know ``name`` or its options.
    """
    problems = import_pymoo("pymoo.problems")
    try:
        problem = problems.get_problem(name, **options)
    except Exception as exc:  # pymoo raises a bare Exception for an unknown name
        raise ValueError(f"pymoo problem {name!r} with options {options!r}: {exc}") from None
    return PymooProblem(problem, bits=bits)
