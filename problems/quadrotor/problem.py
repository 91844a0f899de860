"""The quadrotor identification as an :class:`evo.problem.Problem` (Nemes 2016, section 6).

Genes are the 24 Gray-decoded 16-bit integers of the paper (``6 (K - 1)`` for ``K``
memberships), objectives ``("mse", "max_abs_error", "log10_cond")``, all minimised; every
genome is scored by :func:`problems.quadrotor.scoring.evaluation.evaluate_chromosome`, whose refined genes
are returned for Lamarckian (or Baldwinian) write-back when ``refine`` is on. A degenerate genome
gets :data:`~problems.quadrotor.scoring.evaluation.WORST_OBJECTIVES` and a reason; evaluation never raises
for any genome in range.

The instance pickles as its training arrays and options only; the regression constants are
rebuilt lazily in each process on first use.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from evo.problem import EvaluationResult, GenomeLayout
from problems.quadrotor import final_model
from problems.quadrotor.fuzzy.families import ZADEH, MembershipFamily, parse_family
from problems.quadrotor.fuzzy.genes import GENE_BITS, GENE_MAX
from problems.quadrotor.fuzzy.partitions import check_memberships
from problems.quadrotor.fuzzy.regression import PAPER_ENTRIES, Entry, check_consequent_order
from problems.quadrotor.method import IdentificationMethod, check_evaluation_samples
from problems.quadrotor.physics import PAPER_DT
from problems.quadrotor.scoring.evaluation import MAX_NFEV, OBJECTIVE_NAMES, evaluate_chromosome
from problems.quadrotor.scoring.generalising import (
    HOLDOUT_OBJECTIVE_NAMES,
    SplitData,
    evaluate_generalising,
)
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.scoring.sample_subset import evaluation_subset
from problems.quadrotor.scoring.structure import (
    COMPLEXITY_OBJECTIVE,
    StructuredEvaluator,
    StructureSearch,
)
from problems.quadrotor.solve.regularisation import Regulariser
from problems.quadrotor.solve.training import TrainingData

__all__ = ["QuadrotorProblem", "MIN_TORQUE"]

#: The training torques must reach this magnitude [N m] somewhere: below it (e.g. data scaled
#: by 1e-300) the fit is numerically meaningless and an absolute error target such as the
#: paper's MSE would be met by any model.
MIN_TORQUE = 1e-9


class QuadrotorProblem:
    """Fuzzy grey-box identification of the quadrotor inertia matrix.

    Args:
        t: ``(N,)`` sample times (kept for provenance only).
        q, dq, ddq, tau: ``(N, 3)`` training attitude, rates, accelerations and torques.
        refine: run the variable-projection refinement in every evaluation.
        max_nfev: residual evaluations allowed to each refinement.
        memberships: K, memberships per partition (the paper: 5).
        jacobian: ``"kaufman"`` or ``"golub-pereyra"`` (see :func:`evaluate_chromosome`).
        source: description of the data (recorded by models fitted from this problem).
        holdout: split of the training data into fit and selection parts; with it (or with an
            active ``regulariser``) chromosomes are scored by
            :func:`~problems.quadrotor.scoring.generalising.evaluate_generalising` (objectives
            ``holdout_mse, holdout_max_abs_error, log10_cond``); with neither, by the paper's
            training error (:func:`~problems.quadrotor.scoring.evaluation.evaluate_chromosome`,
            objectives ``mse, max_abs_error, log10_cond``). See :meth:`generalising` for the
            recommended settings.
        regulariser: the penalty of the linear step and the strengths to choose from (a
            :class:`~problems.quadrotor.solve.regularisation.Regulariser`, or a penalty name).
        structure: a :class:`~problems.quadrotor.scoring.structure.StructureSearch` to let the
            chromosome choose the memberships of each partition (generalising scoring only;
            ``memberships`` is then ignored); objectives gain ``n_linear``, the model's number
            of consequents.
        evaluation_samples: with the generalising scoring, chromosomes are scored on an evenly
            spread subset of at most this many samples
            (:func:`~problems.quadrotor.scoring.sample_subset.evaluation_subset`, which keeps the
            attitude range), so an evaluation's cost does not grow with a long log; the final
            model (:meth:`refit`) is fitted on every sample. None: every sample.
        entries: the model's entries and their inputs (default the paper's structure,
            :data:`~problems.quadrotor.fuzzy.regression.PAPER_ENTRIES`).
        family: the membership family of the partitions
            (:mod:`problems.quadrotor.fuzzy.families`; default the paper's Zadeh memberships).
        consequent_order: 1 (local linear consequents, the paper's) or 0 (constants).
    """

    def __init__(
        self,
        t: np.ndarray,
        q: np.ndarray,
        dq: np.ndarray,
        ddq: np.ndarray,
        tau: np.ndarray,
        *,
        refine: bool = True,
        max_nfev: int = MAX_NFEV,
        memberships: int = 5,
        jacobian: str = "kaufman",
        source: str | None = None,
        holdout: HoldoutSplit | None = None,
        regulariser: Regulariser | str | None = None,
        structure: StructureSearch | None = None,
        evaluation_samples: int | None = None,
        entries: Sequence[Entry] = PAPER_ENTRIES,
        family: MembershipFamily | str = ZADEH,
        consequent_order: int = 1,
    ) -> None:
        if not isinstance(refine, bool):
            raise ValueError(f"refine must be a bool; got {refine!r}")
        if isinstance(max_nfev, bool) or not isinstance(max_nfev, int | np.integer) or max_nfev < 1:
            raise ValueError(f"max_nfev must be an integer >= 1; got {max_nfev!r}")
        if jacobian not in ("golub-pereyra", "kaufman"):
            raise ValueError(f"jacobian must be 'golub-pereyra' or 'kaufman'; got {jacobian!r}")
        self.t = np.ascontiguousarray(t, dtype=np.float64)
        self.q = np.ascontiguousarray(q, dtype=np.float64)
        self.dq = np.ascontiguousarray(dq, dtype=np.float64)
        self.ddq = np.ascontiguousarray(ddq, dtype=np.float64)
        self.tau = np.ascontiguousarray(tau, dtype=np.float64)
        if self.t.shape != (self.q.shape[0],):
            raise ValueError(f"t must have shape ({self.q.shape[0]},) like q; got {self.t.shape}")
        with np.errstate(invalid="ignore"):
            largest = float(np.max(np.abs(self.tau), initial=0.0))
        if largest < MIN_TORQUE:
            raise ValueError(
                f"tau: every torque is below {MIN_TORQUE:g} N m in magnitude (largest "
                f"{largest:g}): nothing to identify, and any model's error would look "
                "negligible; are the torques in N m?"
            )
        self.refine = refine
        self.max_nfev = int(max_nfev)
        self.memberships = check_memberships(memberships)
        self.jacobian = jacobian
        self.source = source
        self.entries = tuple(entries)
        self.family = parse_family(family)
        self.consequent_order = check_consequent_order(consequent_order)
        if holdout is not None and not isinstance(holdout, HoldoutSplit):
            raise ValueError(f"holdout must be a HoldoutSplit or None; got {holdout!r}")
        if isinstance(regulariser, str):
            regulariser = Regulariser(regulariser)
        elif regulariser is None:
            regulariser = Regulariser("none")
        elif not isinstance(regulariser, Regulariser):
            raise ValueError(
                f"regulariser must be a Regulariser, a penalty name or None; got {regulariser!r}"
            )
        self.holdout = holdout
        self.regulariser = regulariser
        #: whether chromosomes are scored by the generalising evaluation
        self.generalising_scores = holdout is not None or regulariser.active
        if structure is not None and not isinstance(structure, StructureSearch):
            raise ValueError(f"structure must be a StructureSearch or None; got {structure!r}")
        if structure is not None and not self.generalising_scores:
            raise ValueError(
                "structure: the structure search needs the generalising scoring (a holdout or "
                "a regulariser): the training error alone always prefers the largest model"
            )
        self.structure = structure
        evaluation_samples = check_evaluation_samples(evaluation_samples)
        if evaluation_samples is not None:
            if not self.generalising_scores:
                raise ValueError(
                    "evaluation_samples: only with the generalising scoring (the paper's method "
                    "scores the training error of every sample)"
                )
        self.evaluation_samples = evaluation_samples
        #: the rows the chromosomes are scored on (None: every row)
        self.evaluation_rows: np.ndarray | None = None
        if self.evaluation_samples is not None and self.evaluation_samples < self.q.shape[0]:
            self.evaluation_rows = evaluation_subset(self.t, self.q, self.evaluation_samples)
        self.objective_names: tuple[str, ...] = (
            HOLDOUT_OBJECTIVE_NAMES if self.generalising_scores else OBJECTIVE_NAMES
        )
        if structure is not None:
            self.objective_names = (*self.objective_names, COMPLEXITY_OBJECTIVE)
        self._data: TrainingData | None = None
        self._split: SplitData | None = None
        self._structured: StructuredEvaluator | None = None
        data = self.data  # validate now (shapes, finiteness, ranges, the split)
        if self.generalising_scores:
            self.split_data  # noqa: B018 (validates the split now)
        n_genes = structure.n_genes(data.n_partitions) if structure is not None else data.n_genes
        self.layout = GenomeLayout(n_genes, GENE_BITS)

    # ---- constructors -------------------------------------------------------------------

    @classmethod
    def from_dataset(cls, df: Any, **kwargs: Any) -> QuadrotorProblem:
        """From a data-set table (:mod:`problems.quadrotor.physics.data`)."""
        from problems.quadrotor.physics.data import dataset_arrays

        return cls(*dataset_arrays(df), **kwargs)

    @classmethod
    def for_method(cls, df: Any, method: IdentificationMethod, **kwargs: Any) -> QuadrotorProblem:
        """From a data-set table, scored by ``method`` (an
        :class:`~problems.quadrotor.method.IdentificationMethod`, validated where it was built);
        ``kwargs``: the other options (``refine``, ``max_nfev``, ``memberships``, ``jacobian``,
        ``source``).

        Raises:
            ValueError: ``method`` is not an IdentificationMethod, or ``kwargs`` repeat one of
                its options.
        """
        if not isinstance(method, IdentificationMethod):
            raise ValueError(f"method must be an IdentificationMethod; got {method!r}")
        options = method.problem_options()
        repeated = sorted(set(kwargs) & set(options))
        if repeated:
            raise ValueError(f"{', '.join(repeated)}: given by the method, not as an option")
        return cls.from_dataset(df, **options, **kwargs)

    @classmethod
    def generalising(cls, df: Any, **kwargs: Any) -> QuadrotorProblem:
        """From a data-set table, scored by the generalising method (the recommended setting).

        The hold-out split and regulariser of the default
        :class:`~problems.quadrotor.method.IdentificationMethod` (blocked cross-validation,
        the smoothness-regularised linear step with its strength chosen per chromosome), every
        sample scored; ``kwargs`` override any of it.
        """
        default = IdentificationMethod()
        kwargs.setdefault("holdout", default.holdout)
        kwargs.setdefault("regulariser", default.regulariser)
        return cls.from_dataset(df, **kwargs)

    @classmethod
    def paper(cls, dt: float = PAPER_DT, params: Any = None, **kwargs: Any) -> QuadrotorProblem:
        """The paper's training data: paper trajectory, sample spacing ``dt``, paper inertias."""
        from problems.quadrotor.physics.data import simulate_dataset

        df = simulate_dataset("paper", dt=dt, params=params)
        kwargs.setdefault("source", f"simulate_dataset('paper', dt={dt!r}, params={params!r})")
        return cls.from_dataset(df, **kwargs)

    # ---- the Problem protocol -----------------------------------------------------------

    @property
    def data(self) -> TrainingData:
        """The training set with its regression constants (built on first use)."""
        if self._data is None:
            self._data = TrainingData(
                self.q,
                self.dq,
                self.ddq,
                self.tau,
                memberships=self.memberships,
                source=self.source,
                **self._model_class,
            )
        return self._data

    @property
    def _model_class(self) -> dict[str, Any]:
        return {
            "entries": self.entries,
            "family": self.family,
            "consequent_order": self.consequent_order,
        }

    @property
    def split_data(self) -> SplitData:
        """The training set (or its evaluation subset) split into fit and selection parts,
        with its regulariser."""
        if self._split is None:
            rows = self.evaluation_rows
            pick = (lambda a: a) if rows is None else (lambda a: a[rows])
            self._split = SplitData(
                pick(self.t),
                pick(self.q),
                pick(self.dq),
                pick(self.ddq),
                pick(self.tau),
                self.holdout,
                self.regulariser,
                memberships=self.memberships,
                source=self.source,
                **self._model_class,
            )
        return self._split

    @property
    def structured(self) -> StructuredEvaluator:
        """The structure-search evaluator (only with ``structure``)."""
        if self.structure is None:
            raise ValueError("this problem has a fixed structure (no StructureSearch)")
        if self._structured is None:
            self._structured = StructuredEvaluator(self.split_data, self.structure)
        return self._structured

    def resolve(self, genes: np.ndarray) -> tuple[SplitData, np.ndarray]:
        """``(split data, fixed-structure genes)`` of a genome of the generalising scoring: the
        genome itself on :attr:`split_data`, or, with a structure search, its decoded
        structure's data and active genes."""
        if self.structure is not None:
            return self.structured.resolve(genes)
        return self.split_data, np.asarray(genes)

    def refit(self, genes: np.ndarray, regularisation: float, provenance: dict | None = None):
        """The final model of a genome of the generalising scoring: its partitions, the
        consequents refitted on every training sample at strength ``regularisation`` (in
        chunks, without the full regression matrix, when the chromosomes were scored on a
        subset)."""
        from problems.quadrotor.scoring.generalising import refit_model
        from problems.quadrotor.scoring.streamed import streamed_refit

        data, genes = self.resolve(genes)
        if self.evaluation_rows is None:
            return refit_model(genes, data, regularisation, provenance)
        prov = {"evaluation_samples": data.full.regression.n_samples, **(provenance or {})}
        return streamed_refit(
            genes, data, regularisation, self.q, self.dq, self.ddq, self.tau, provenance=prov
        )

    def model_of(self, genes: np.ndarray, provenance: dict | None = None):
        """``(model, selection)``: the final model of one genome and its selection step's
        held-out errors (None for the paper's method); :func:`~problems.quadrotor.final_model.
        model_of`.

        Raises:
            NoUsableModel: the chromosome is degenerate.
        """
        return final_model.model_of(self, genes, provenance)

    def final_model(self, front_genes: np.ndarray, front_objectives: np.ndarray, provenance=None):
        """The identified model of a run's front: its best member on the first objective,
        refitted (:func:`~problems.quadrotor.final_model.final_model`, a
        :class:`~problems.quadrotor.final_model.FinalModel`).

        Raises:
            NoUsableModel: every member failed, or the chosen one is degenerate.
        """
        return final_model.final_model(self, front_genes, front_objectives, provenance)

    def evaluate_one(self, genes: np.ndarray):
        """The full :class:`~problems.quadrotor.scoring.evaluation.ChromosomeEvaluation` of one genome."""
        if self.structure is not None:
            return self.structured.evaluate(
                genes, refine=self.refine, max_nfev=self.max_nfev, jacobian=self.jacobian
            )
        if self.generalising_scores:
            return evaluate_generalising(
                genes,
                self.split_data,
                refine=self.refine,
                max_nfev=self.max_nfev,
                jacobian=self.jacobian,
            )
        return evaluate_chromosome(
            genes, self.data, refine=self.refine, max_nfev=self.max_nfev, jacobian=self.jacobian
        )

    def fingerprint(self) -> dict[str, Any]:
        """What a checkpoint of a run on this problem must match (:class:`evo.problem.Problem`).

        ``data_sha256``: :func:`~problems.quadrotor.physics.data.data_digest` of ``(t, q, dq, ddq,
        tau)``; and the options ``method`` (``"generalising"`` or ``"paper"``), ``refine``,
        ``max_nfev``, ``memberships``, ``jacobian``, ``holdout`` and ``regulariser``. The
        ``source`` text is not part of it: the same data under another file name is the same
        problem.
        """
        from problems.quadrotor.physics.data import data_digest

        out = {
            "data_sha256": data_digest(self.t, self.q, self.dq, self.ddq, self.tau),
            "method": "generalising" if self.generalising_scores else "paper",
            "refine": self.refine,
            "max_nfev": self.max_nfev,
            "memberships": self.memberships,
            "jacobian": self.jacobian,
            "holdout": self.holdout.to_dict() if self.holdout is not None else None,
            "regulariser": {
                "penalty": self.regulariser.penalty,
                "lambdas": [float(v) for v in self.regulariser.lambdas],
            },
        }
        if self.structure is not None:  # absent otherwise: earlier checkpoints stay valid
            out["structure"] = self.structure.to_dict()
        if self.evaluation_samples is not None:
            out["evaluation_samples"] = self.evaluation_samples
        if self.entries != PAPER_ENTRIES:  # absent for the paper's model class (as above)
            out["entries"] = [[e.name, list(e.index), list(e.inputs)] for e in self.entries]
        if self.family != ZADEH:
            out["family"] = self.family.spec
        if self.consequent_order != 1:
            out["consequent_order"] = self.consequent_order
        return out

    def describe_fingerprint_difference(self, option: str, stored: Any, now: Any) -> str | None:
        """A checkpoint's differing :meth:`fingerprint` field in a user's words (the engine's
        ``CheckpointMismatchError.explain``): the training data by their digest's prefix;
        None (the engine's wording) for the options."""
        if option == "data_sha256":
            return (
                f"the training data differ (SHA-256 of t, q, dq, ddq, tau: {str(stored)[:12]} in "
                f"the checkpoint, {str(now)[:12]} now)"
            )
        return None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_data"] = None  # arrays and options only; rebuilt lazily by the worker
        state["_split"] = None
        state["_structured"] = None
        return state

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Evaluate a batch of genomes.

        Args:
            genes: ``(B, n_genes)`` integers in [0, 65535].

        Returns:
            ``objectives`` ``(B, 3)``, refined ``genes`` ``(B, n_genes)`` (None when ``refine``
            is off), ``reasons`` for degenerate genomes (their ``failed`` flag stays False: the
            worst-case objectives are finite and rank them last).

        Raises:
            ValueError: if ``genes`` has the wrong shape, is not integral or is out of range.
        """
        arr = np.asarray(genes)
        n = self.layout.n_genes
        if arr.ndim != 2 or arr.shape[1] != n:
            raise ValueError(f"genes must have shape (batch_size, {n}); got shape {arr.shape}")
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"genes must be an integer array; got dtype {arr.dtype}")
        if arr.size and (arr.min() < 0 or arr.max() > GENE_MAX):
            raise ValueError(
                f"genes must lie in [0, {GENE_MAX}]; got values in [{arr.min()}, {arr.max()}]"
            )
        B = arr.shape[0]
        objectives = np.empty((B, len(self.objective_names)))
        refined = np.empty((B, n), dtype=np.int64) if self.refine else None
        reasons: list[str] = []
        for b in range(B):
            ev = self.evaluate_one(arr[b])
            objectives[b] = ev.objectives
            if refined is not None:
                refined[b] = ev.genes
            reasons.append(ev.reason)
        return EvaluationResult(objectives=objectives, genes=refined, reasons=reasons)

    def __repr__(self) -> str:
        return (
            f"QuadrotorProblem(n_samples={self.q.shape[0]}, memberships={self.memberships}, "
            f"refine={self.refine}, max_nfev={self.max_nfev}, jacobian={self.jacobian!r}, "
            f"holdout={self.holdout.spec() if self.holdout else None!r}, "
            f"regulariser={self.regulariser.penalty!r}, "
            f"structure={self.structure.spec() if self.structure else None!r})"
        )
