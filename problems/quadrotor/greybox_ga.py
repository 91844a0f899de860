"""The GA on the grey-box's correction: the rigid prior kept, the fuzzy correction's knots searched.

The model is :mod:`problems.quadrotor.greybox`'s, ``D(q) = W^T I W + D_f(q)``: the rigid
body's six tensor entries unpenalised, the correction's consequents ridge-penalised toward zero.
The deterministic grey-box chooses the correction among a few classes on *uniform* knots; this
GA searches the correction's class itself. Its chromosome (:class:`CorrectionProblem`) holds,
per partition of the correction (every entry of D on phi and on theta), a count gene (its knot
count, in ``knots``, default :data:`DEFAULT_KNOTS`) and the ``a`` genes of its interior knots
(mapped to positions by the paper's a -> b map, eq. 18, as the smooth GA's), and one gene for
the consequents' order (0: constants, 1: local linear). A chromosome's objectives are

1. the blocked cross-validation MSE of that grey-box, its strength chosen among ``lambdas``
   (:class:`~problems.quadrotor.greybox.GreyBoxScoring`, the same cross-validation as
   ``--method greybox``: :func:`~problems.quadrotor.solve.choose_lambda_cv`);
2. the correction's size, its number of consequents,

ranked by the engine's multi-objective ranking as the flagship's are. A chromosome whose knots
leave an interval with less than 1 % of the samples (:mod:`problems.quadrotor.fuzzy.support`)
fails.

As :mod:`problems.quadrotor.smooth_ga` does, the final choice is nested
(:mod:`problems.quadrotor.nested_choice`): the GA and the deterministic grey-box see only the
inner part of the training flight, the deterministic grey-box's candidate classes (uniform
knots) are in the initial population (:attr:`GreyBoxGA.initial_genes`), and the GA front's
best (lowest cross-validation error) and the deterministic grey-box are compared on the outer
part. The winner delivers its result on the whole training set: the GA's correction class
refitted there (strength chosen again by cross-validation), or ``fit_greybox`` run on it (what
``--method greybox`` delivers). The test window is never read.

Deterministic given the GA's seed.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from evo.problem import EvaluationResult, GenomeLayout
from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.final_model import FinalModel, NoUsableModel
from problems.quadrotor.fuzzy.genes import GENE_MAX, split_groups
from problems.quadrotor.greybox import (
    DEFAULT_CORRECTIONS,
    GREYBOX_LAMBDAS,
    CorrectionClass,
    GreyBoxFit,
    GreyBoxModel,
    GreyBoxScore,
    GreyBoxScoring,
    fit_greybox,
)
from problems.quadrotor.nested_choice import NESTED_SPLIT, NestedPick, pick_nested, split_nested
from problems.quadrotor.scoring import HoldoutSplit, StructureSearch
from problems.quadrotor.scoring.evaluation import group_breakpoints

__all__ = ["DEFAULT_KNOTS", "CorrectionProblem", "GreyBoxGA"]

#: Knot counts per partition the GA chooses from (2: no interior knot; 3: one), the range of
#: the deterministic grey-box's classes.
DEFAULT_KNOTS = StructureSearch(2, 3)
#: Genes of 16 bits (the smooth GA's).
BITS = 16


class CorrectionProblem:
    """The GA's problem: grey-box corrections scored by blocked cross-validation (module
    docstring). Picklable (arrays and small objects only).

    Args:
        scoring: the cross-validation of the training (inner) set.
        knots: the knot counts per partition.
        lambdas: the correction's candidate strengths (positive).
    """

    objective_names = ("cv_mse", "n_correction")

    def __init__(
        self, *, scoring: GreyBoxScoring, knots: StructureSearch, lambdas: tuple[float, ...]
    ) -> None:
        if not isinstance(knots, StructureSearch):
            raise ValueError(f"knots must be a StructureSearch; got {knots!r}")
        lambdas = tuple(float(v) for v in lambdas)
        if not lambdas or not all(math.isfinite(v) and v > 0 for v in lambdas):
            raise ValueError(f"lambdas must be positive finite numbers; got {lambdas!r}")
        self.scoring, self.knots, self.lambdas = scoring, knots, lambdas
        self.n_partitions = scoring.n_partitions(CorrectionClass(2, 1))
        self.layout = GenomeLayout(knots.n_genes(self.n_partitions) + 1, BITS)

    def fingerprint(self) -> dict[str, Any]:
        return {
            "knots": self.knots.spec(),
            "lambdas": list(self.lambdas),
            "n_scored": self.scoring.n,
            "torques": float(np.sum(self.scoring.y**2)),
        }

    def correction(self, genes: np.ndarray) -> CorrectionClass:
        """The correction class a genome chooses: knot counts and positions per partition,
        consequent order."""
        genes = np.asarray(genes, dtype=np.int64)
        ks, active = self.knots.decode(genes[:-1], self.n_partitions)
        bs = group_breakpoints(split_groups(active, [k - 1 for k in ks]))
        order = int(genes[-1] > GENE_MAX // 2)
        return CorrectionClass(tuple(ks), order, tuple(tuple(float(v) for v in b) for b in bs))

    def genes_of(self, cls: CorrectionClass) -> np.ndarray:
        """The chromosome of a class on uniform knots (e.g. a deterministic grey-box's)."""
        ks = (cls.knots,) * self.n_partitions if isinstance(cls.knots, int) else cls.knots
        order = GENE_MAX if cls.consequent_order else 0
        return np.concatenate([self.knots.chromosome(tuple(ks)), [order]]).astype(np.int64)

    def best_score(self, cls: CorrectionClass, all_scores: bool = True) -> GreyBoxScore:
        """``cls`` at its cross-validated strength (ties keep the stronger; with
        ``all_scores=False`` the pruned search: the same lowest score, fewer fold fits, a
        tie kept by the search's own order)."""
        scores = [
            s for s in self.scoring.score(cls, self.lambdas, all_scores) if s.cv_mse == s.cv_mse
        ]
        if not scores:
            raise ValueError("no strength gives a positive definite normal matrix in every fold")
        best = scores[0]
        for s in scores[1:]:
            if s.cv_mse < best.cv_mse - self.scoring.floor:
                best = s
        return best

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """``(B, n_genes)`` -> objectives ``(B, 2)``: cross-validation MSE, consequents."""
        genes = np.atleast_2d(np.asarray(genes, dtype=np.int64))
        obj = np.full((genes.shape[0], 2), np.nan)
        failed = np.zeros(genes.shape[0], dtype=bool)
        reasons = [""] * genes.shape[0]
        for i, g in enumerate(genes):
            cls = self.correction(g)
            why = self.scoring.unsupported(cls)
            if why:
                failed[i], reasons[i] = True, why
                continue
            try:  # the fitness needs the lowest score only: the pruned search
                best = self.best_score(cls, all_scores=False)
            except (ValueError, np.linalg.LinAlgError) as exc:
                failed[i], reasons[i] = True, str(exc)
                continue
            obj[i] = best.cv_mse, self.scoring.n_correction(cls)
        return EvaluationResult(obj, failed=failed, reasons=reasons)


@dataclass(frozen=True, eq=False)
class GreyBoxGA:
    """The grey-box correction GA of one training set (module docstring); build with
    :meth:`build`.

    Attributes:
        train: the whole training set (a data-set table).
        inner, outer: its two parts (``nested``).
        nested: the split of ``train``.
        problem: the GA's problem on ``inner``.
        reference: the deterministic grey-box on ``inner``.
        options: :func:`~problems.quadrotor.greybox.fit_greybox`'s options (``lambdas``,
            ``holdout``, ``evaluation_samples``, ``source``) for the final fit.
    """

    train: Any
    inner: Any
    outer: Any
    nested: HoldoutSplit
    problem: CorrectionProblem
    reference: GreyBoxFit
    options: dict[str, Any]

    #: what the sweep calls the reference when the nested choice keeps it
    reference_name = "greybox"

    @classmethod
    def build(
        cls,
        train: Any,
        *,
        nested: HoldoutSplit = NESTED_SPLIT,
        knots: StructureSearch = DEFAULT_KNOTS,
        lambdas: tuple[float, ...] = GREYBOX_LAMBDAS,
        holdout: HoldoutSplit | None = None,
        evaluation_samples: int | None = 3000,
        source: str | None = None,
    ) -> GreyBoxGA:
        """Split ``train``, fit the deterministic grey-box on the inner part, build the GA's
        problem there.

        Args:
            train: a data-set table.
            nested: the nested hold-out (a single split).
            knots: knot counts per partition the GA chooses from.
            lambdas: the correction's candidate strengths.
            holdout: the cross-validation (default 8 blocks, as ``--method greybox``).
            evaluation_samples: score on an evenly spread subset of at most this many samples.
            source: recorded in the model's provenance.

        Raises:
            ValueError: a bad option (named) or a part too small.
        """
        holdout = HoldoutSplit() if holdout is None else holdout
        options = {
            "lambdas": tuple(float(v) for v in lambdas),
            "holdout": holdout,
            "evaluation_samples": evaluation_samples,
            "source": source,
        }
        inner, outer = split_nested(train, nested)
        reference = fit_greybox(inner, **options)
        scoring = GreyBoxScoring.build(
            inner, holdout=holdout, evaluation_samples=evaluation_samples
        )
        problem = CorrectionProblem(scoring=scoring, knots=knots, lambdas=options["lambdas"])
        return cls(train, inner, outer, nested, problem, reference, options)

    @property
    def knots(self) -> StructureSearch:
        return self.problem.knots

    @property
    def reference_genes(self) -> np.ndarray:
        """``(n_genes,)``: the deterministic grey-box's class on the inner part (its first
        class when it chose the rigid body alone)."""
        chosen = self.reference.best.correction
        return self.problem.genes_of(chosen if chosen is not None else DEFAULT_CORRECTIONS[0])

    @property
    def initial_genes(self) -> np.ndarray:
        """``(n, n_genes)`` for ``evo.run(initial_genes=...)``: every class of the
        deterministic grey-box within the knot range, on uniform knots."""
        k = self.knots
        rows = [
            self.problem.genes_of(c)
            for c in DEFAULT_CORRECTIONS
            if k.min_memberships <= c.knots <= k.max_memberships
        ]
        return np.array(rows or [self.reference_genes], dtype=np.int64)

    def inner_model(self, genes: np.ndarray) -> GreyBoxModel:
        """``genes``'s grey-box fitted on the inner part at its cross-validated strength.

        Raises:
            NoUsableModel: its knots are not supported by the inner part.
        """
        cls = self.problem.correction(genes)
        why = self.problem.scoring.unsupported(cls)
        if why:
            raise NoUsableModel(why)
        best = self.problem.best_score(cls)
        return self.problem.scoring.refit(best, self.options["source"])

    def outer_mse(self, genes: np.ndarray) -> float:
        """Torque MSE on the outer part of ``genes``'s model fitted on the inner part."""
        return torque_errors(self.inner_model(genes), self.outer).mse

    @functools.cached_property
    def _full_scoring(self) -> GreyBoxScoring:
        return GreyBoxScoring.build(
            self.train,
            holdout=self.options["holdout"],
            evaluation_samples=self.options["evaluation_samples"],
        )

    @functools.cached_property
    def _full_reference(self) -> GreyBoxFit:
        """``fit_greybox`` on the whole training set (seed-free: once per plan)."""
        return fit_greybox(self.train, **self.options)

    def unsupported_on_train(self, genes: np.ndarray) -> str:
        """``""``, or why the knots of ``genes`` are not supported by the whole training set."""
        return self._full_scoring.unsupported(self.problem.correction(genes))

    def reference_outer_mse(self) -> float:
        """The deterministic grey-box's (inner fit) outer-part torque MSE (seed-free)."""
        return torque_errors(self.reference.model, self.outer).mse

    def pick(
        self, front_genes: Any, front_objectives: Any, reference_mse: float | None = None
    ) -> NestedPick:
        """The nested choice between the GA front's best and the deterministic grey-box."""
        ref = self.reference_outer_mse() if reference_mse is None else reference_mse
        return pick_nested(
            front_genes, front_objectives, ref, self.outer_mse, self.unsupported_on_train
        )

    def summary(self, selection: dict[str, Any] | None) -> dict[str, Any]:
        """How the run chose its model, for ``identify``'s summary (JSON-able)."""
        return {
            "name": "greybox-ga",
            "objectives": list(self.problem.objective_names),
            "knots": self.knots.to_dict(),
            "holdout": self.options["holdout"].to_dict(),
            "lambdas": list(self.options["lambdas"]),
            "evaluation_samples": self.options["evaluation_samples"],
            "regularisation": (selection or {}).get("regularisation"),
            "inner_greybox": self.reference.summary(),
            "nested": (selection or {}).get("nested"),
        }

    def final_model(
        self, front_genes: Any, front_objectives: Any, provenance: dict | None = None
    ) -> FinalModel:
        """The identified model: the GA front's best or the deterministic grey-box, whichever
        predicts the outer part better, delivered on the whole training set (module docstring).

        Returns:
            A :class:`~problems.quadrotor.final_model.FinalModel`; ``index`` is the GA front's
            row of the chosen member, or -1 for the deterministic grey-box (``genes`` then
            its class's chromosome, ``objectives`` its cross-validation MSE and size on all
            the training data). ``selection`` holds the choice (``nested``) and the strength.
        """
        pick = self.pick(front_genes, front_objectives)
        nested: dict[str, Any] = {
            "split": self.nested.spec(),
            "n_inner": len(self.inner),
            "n_outer": len(self.outer),
            "greybox": {**self.reference.best.to_dict(), "outer_mse": pick.reference_mse},
            "chosen": "ga" if pick.row >= 0 else "greybox",
        }
        if pick.ga_row is not None:
            ga_cls = self.problem.correction(np.asarray(front_genes)[pick.ga_row])
            nested["ga"] = {**ga_cls.to_dict(), "outer_mse": pick.ga_mse}
            if pick.unsupported:
                nested["ga"]["unsupported"] = pick.unsupported
        full = self._full_scoring
        if pick.row >= 0:
            genes = np.asarray(front_genes)[pick.row]
            cls = self.problem.correction(genes)
            full_problem = CorrectionProblem(
                scoring=full, knots=self.knots, lambdas=self.problem.lambdas
            )
            best = full_problem.best_score(cls)
            model = full.refit(best, self.options["source"])
            n_corr = full.n_correction(cls)
        else:
            fit = self._full_reference
            model, best = GreyBoxModel.from_dict(fit.model.to_dict()), fit.best  # a copy
            cls = best.correction
            genes = self.problem.genes_of(cls) if cls is not None else np.zeros(0, np.int64)
            n_corr = full.n_correction(cls) if cls is not None else 0
            nested["greybox"]["full"] = best.to_dict()
        objectives = np.array([best.cv_mse, n_corr], dtype=float)
        model.provenance.update(
            {
                **(provenance or {}),
                "method": "greybox-ga",
                "nested": nested,
                "objectives": dict(
                    zip(CorrectionProblem.objective_names, objectives.tolist(), strict=True)
                ),
            }
        )
        strength = None if math.isinf(best.regularisation) else best.regularisation
        selection = {"nested": nested, "regularisation": strength}
        return FinalModel(model, pick.row, np.asarray(genes), objectives, selection)
