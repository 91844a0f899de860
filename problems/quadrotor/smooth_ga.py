"""The GA on the smooth model class, with a final choice made on data neither search saw.

Issue 24's default identification. Four steps, each deterministic given the GA's seed:

1. **Nested hold-out.** The training flight is split once (:data:`NESTED_SPLIT`): an *outer*
   part of time blocks spread over the flight (20 %, so it covers the attitude range the
   rest does) and an *inner* part (the rest, less a guard gap at every boundary). Both searches
   below see only the inner part.
2. **Class search** (:func:`~problems.quadrotor.class_search.search_model_class`) on the inner
   part: cubic B-spline memberships, uniform knots, the knot count and each entry's inputs
   chosen by cross-validation. No random numbers.
3. **The GA** on the inner part (:attr:`SmoothGA.problem`): the generalising scoring (the
   same blocked cross-validation of the smoothness-regularised fit), the class search's family
   and entries, and a chromosome of one count gene per partition (its knot count, in
   :data:`DEFAULT_KNOTS`) and the ``a`` genes of its interior knots, mapped to positions by the
   paper's a -> b map (eq. 18): the same meaning as the Zadeh breakpoints. The class search's
   own point (its knot count, uniform knots) is in the initial population
   (:attr:`SmoothGA.initial_genes`), so generation 0 already holds the untuned smooth model.
4. **The final choice** (:meth:`SmoothGA.final_model`): the GA front's best (lowest
   cross-validation error) and the class search's model, both fitted on the inner part, are
   compared by their torque MSE on the outer part. The outer part decides which of the two
   procedures to trust; the winner then delivers its result on the whole training set: the
   GA's chromosome refitted on all of it (strength chosen again by cross-validation), or the
   class search run again on all of it (its knots and entries chosen by cross-validation on
   every sample, as ``--method smooth`` does: 80 % of the data choose the entries less well,
   e.g. D(q) 1.13 % off instead of 0.58 % on ``small-sines-angles``).

No delivered model has a membership transition the data do not support: the B-spline scoring
rejects knots with an interval holding less than 1 % of the samples
(:mod:`problems.quadrotor.fuzzy.support`), in the class search, the GA and the refinement,
and the final choice rejects a GA point whose intervals the whole training set does not
support so (``nested["ga"]["unsupported"]``).

Why the choice is stable: the GA scores thousands of chromosomes on the same cross-validation
folds, so its best cross-validation error is biased low, the more so the longer it runs
(docs/identification.md measures that drift). The outer part was used by neither search, so
its error is an unbiased estimate for both candidates; a GA point that only fits the folds'
noise loses to the class search's model, which is itself a fixed, seed-free reference. The
final model's error is therefore bounded, up to the outer part's own estimation noise, by the
class search's, whatever the seed or the run length.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from problems.quadrotor.assessment import torque_errors
from problems.quadrotor.class_search import ClassChoice, search_model_class
from problems.quadrotor.final_model import FinalModel
from problems.quadrotor.fuzzy import uniform_genes
from problems.quadrotor.fuzzy.genes import split_groups
from problems.quadrotor.nested_choice import NESTED_SPLIT, pick_nested, split_nested
from problems.quadrotor.problem import QuadrotorProblem
from problems.quadrotor.scoring import HoldoutSplit, StructureSearch, evaluate_generalising
from problems.quadrotor.scoring.evaluation import group_breakpoints

__all__ = ["DEFAULT_KNOTS", "NESTED_SPLIT", "SmoothGA"]

#: Knot counts the GA chooses from per partition (2: no interior knot, 4 cubic memberships;
#: 3: one, 5 memberships). Up to 5 knots cost 1.4 times the paper's evaluation on its data and
#: the class search picks 2 or 3 on every case (docs/identification.md, evaluation cost).
DEFAULT_KNOTS = StructureSearch(2, 3)


@dataclass(frozen=True)
class SmoothGA:
    """The smooth-class GA of one training set (module docstring); build with :meth:`build`.

    Attributes:
        train: the whole training set (a data-set table).
        inner, outer: its two parts (:data:`NESTED_SPLIT`).
        choice: the class search on ``inner``.
        problem: the GA's problem on ``inner``.
        nested: the split of ``train`` into ``inner`` and ``outer``.
        knots: the knot counts of the chromosome.
        problem_options: the options of ``problem`` beyond the model class (hold-out,
            regulariser, evaluation subset, refinement, source), for the final refit.
    """

    train: Any
    inner: Any
    outer: Any
    choice: ClassChoice
    problem: QuadrotorProblem
    nested: HoldoutSplit
    knots: StructureSearch
    problem_options: dict[str, Any] = field(repr=False)

    #: what the sweep calls the reference when the nested choice keeps it
    reference_name = "class_search"

    @classmethod
    def build(
        cls,
        train: Any,
        *,
        nested: HoldoutSplit = NESTED_SPLIT,
        knots: StructureSearch | None = None,
        family: str = "bspline4",
        **problem_options: Any,
    ) -> SmoothGA:
        """Split ``train``, run the class search on the inner part and build the GA's problem.

        Args:
            train: a data-set table.
            nested: the nested hold-out (a single split: ``"blocks"`` or ``"final"``).
            knots: knot counts per partition (default :data:`DEFAULT_KNOTS`, widened to the
                class search's knot count if it chose one outside it).
            family: the membership family of the class search and the GA.
            **problem_options: options of :meth:`QuadrotorProblem.generalising` (``holdout``,
                ``regulariser``, ``evaluation_samples``, ``refine``, ``max_nfev``,
                ``jacobian``, ``source``).

        Raises:
            ValueError: ``nested`` is a cross-validation split, a part is too small, or a
                problem option is invalid (the message says which).
        """
        if knots is not None and not isinstance(knots, StructureSearch):
            raise ValueError(f"knots must be a StructureSearch; got {knots!r}")
        inner, outer = split_nested(train, nested)
        choice = search_model_class(inner, family=family, **_search_options(problem_options))
        if knots is None:  # the default range, widened to hold the class search's choice
            chosen = choice.best.model_class.knots
            knots = StructureSearch(
                min(DEFAULT_KNOTS.min_memberships, chosen),
                max(DEFAULT_KNOTS.max_memberships, chosen),
            )
        problem = _class_problem(inner, choice, knots, problem_options)
        return cls(train, inner, outer, choice, problem, nested, knots, dict(problem_options))

    @property
    def reference_genes(self) -> np.ndarray:
        """``(n_genes,)``: the class search's point, its knot count everywhere, uniform knots."""
        k = self.choice.best.model_class.knots
        if not self.knots.min_memberships <= k <= self.knots.max_memberships:
            raise ValueError(
                f"the class search chose {k} knots, outside the GA's range {self.knots.spec()}"
            )
        n = self.problem.data.n_partitions
        return self.knots.chromosome((k,) * n)

    @property
    def initial_genes(self) -> np.ndarray:
        """``(1, n_genes)`` genes for ``evo.run(initial_genes=...)``: :attr:`reference_genes`."""
        return self.reference_genes[None, :]

    def full_problem(self) -> QuadrotorProblem:
        """The GA's problem on the whole training set (the final refit's)."""
        return _class_problem(self.train, self.choice, self.knots, self.problem_options)

    def full_class_search(self) -> ClassChoice:
        """The class search run on the whole training set (what the class search delivers when
        the nested choice trusts it: :meth:`final_model`)."""
        family = self.choice.best.model_class.family
        return search_model_class(
            self.train, family=family, **_search_options(self.problem_options)
        )

    def unsupported_on_train(self, genes: np.ndarray) -> str:
        """``""``, or why the knots of ``genes`` are not supported by the whole training set
        (:meth:`~problems.quadrotor.fuzzy.regression.TorqueRegression.unsupported_interval`)."""
        data, fixed = self.full_problem().resolve(genes)
        bs = group_breakpoints(split_groups(fixed, data.group_sizes))
        return data.fit.regression.unsupported_interval(bs)

    def outer_mse(self, genes: np.ndarray) -> float:
        """Torque MSE on the outer part of ``genes``'s model fitted on the inner part."""
        model, _ = self.problem.model_of(genes)
        return torque_errors(model, self.outer).mse

    def reference_outer_mse(self) -> float:
        """The class search's point's :meth:`outer_mse` (seed-free)."""
        return self.outer_mse(self.reference_genes)

    def pick(self, front_genes: Any, front_objectives: Any, reference_mse: float | None = None):
        """The nested choice (:func:`~problems.quadrotor.nested_choice.pick_nested`) between
        the GA front's best and the class search's point, without the refit; its knots must
        be supported by the whole training set too (every interval holds its share of the
        samples there), or the refit would deliver a model they are not."""
        ref = self.reference_outer_mse() if reference_mse is None else reference_mse
        return pick_nested(
            front_genes, front_objectives, ref, self.outer_mse, self.unsupported_on_train
        )

    def final_model(
        self, front_genes: Any, front_objectives: Any, provenance: dict | None = None
    ) -> FinalModel:
        """The identified model: the GA front's best or the class search's point, whichever
        predicts the outer part better; the GA's chromosome is refitted on the whole training
        set, the class search is run again on it (module docstring, step 4).

        Args:
            front_genes: ``(n, n_genes)`` the GA front's genomes.
            front_objectives: ``(n, n_objectives)`` their objectives.
            provenance: recorded in the model, with the choice (``nested``).

        Returns:
            A :class:`~problems.quadrotor.final_model.FinalModel`; ``index`` is the GA front's
            row of the chosen member, or -1 for the class search, whose ``genes`` and
            ``objectives`` are then those of the class search on all the training data (its
            own problem's layout: uniform knots of its chosen class).

        Raises:
            NoUsableModel: the chosen chromosome is degenerate on the whole training set.
        """
        reference = self.reference_genes
        ref_mse = self.outer_mse(reference)
        nested: dict[str, Any] = {
            "split": self.nested.spec(),
            "n_inner": len(self.inner),
            "n_outer": len(self.outer),
            "class_search": {**self.choice.best.model_class.to_dict(), "outer_mse": ref_mse},
        }
        pick = self.pick(front_genes, front_objectives, ref_mse)
        genes, objectives, row = reference, None, pick.row
        if pick.ga_row is not None:
            nested["ga"] = {
                "knots": list(
                    self.knots.counts(
                        np.asarray(front_genes)[pick.ga_row], self.problem.data.n_partitions
                    )
                ),
                "outer_mse": pick.ga_mse,
            }
            if pick.unsupported:
                nested["ga"]["unsupported"] = pick.unsupported
        if row >= 0:
            genes = np.asarray(front_genes)[row]
            objectives = np.asarray(front_objectives, dtype=float)[row]
        nested["chosen"] = "ga" if row >= 0 else "class_search"
        if row >= 0:  # the GA's chromosome, its partitions refitted on all the training data
            full = self.full_problem()
        else:  # the class search trusted: its own result on all the training data
            search = self.full_class_search()
            nested["class_search"]["full"] = {
                **search.best.model_class.to_dict(),
                "cv_mse": search.best.cv_mse,
            }
            full = search.best.problem
            genes = uniform_genes(full.data.n_partitions, full.split_data.structure)
            objectives = evaluate_generalising(genes, full.split_data, refine=False).objectives
        prov = {
            **(provenance or {}),
            "nested": nested,
            "objectives": dict(zip(full.objective_names, map(float, objectives), strict=True)),
            "genes": np.asarray(genes).tolist(),
        }
        model, selection = full.model_of(genes, prov)
        selection = {**(selection or {}), "nested": nested}
        return FinalModel(model, row, np.asarray(genes), np.asarray(objectives), selection)


def _search_options(options: dict[str, Any]) -> dict[str, Any]:
    """The options of ``options`` that the class search takes."""
    return {
        k: v
        for k, v in options.items()
        if k in ("holdout", "regulariser", "evaluation_samples", "source")
    }


def _class_problem(
    df: Any, choice: ClassChoice, knots: StructureSearch, options: dict[str, Any]
) -> QuadrotorProblem:
    """The GA's problem on ``df``: the class search's entries, family and consequents, knot
    counts and positions as genes (the data are checked against the class search's size)."""
    mc = choice.best.model_class
    return QuadrotorProblem.generalising(
        df,
        entries=mc.entries,
        family=mc.family,
        consequent_order=mc.consequent_order,
        memberships=mc.knots,
        structure=knots,
        **options,
    )
