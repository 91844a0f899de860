"""The identification method: how chromosomes are scored, as one frozen, validated object.

:class:`IdentificationMethod` holds the scoring (the paper's training error, or the generalising
method's held-out error), the hold-out split, the regulariser, the structure search and the
evaluation subset. Each default and each bound check lives here, once; a command builds the
object at its edge from its flags (:meth:`IdentificationMethod.from_options`) or from a TOML
table (:meth:`IdentificationMethod.from_dict`) and hands it, typed, to
:meth:`QuadrotorProblem.for_method <problems.quadrotor.problem.QuadrotorProblem.for_method>`.

``None`` means one thing in every field: *none of it* (no hold-out, no structure search, no
evaluation subset). A field a command did not set is simply not passed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from evo.messages import shown

# the defining modules, not the faces: the face of scoring/ loads every scoring module, one
# import level more on the longest chain (tests/problems/quadrotor/test_layout.py)
from problems.quadrotor.scoring.holdout import HoldoutSplit, parse_holdout
from problems.quadrotor.scoring.structure import StructureSearch
from problems.quadrotor.solve import Regulariser

__all__ = [
    "DEFAULT_EVALUATION_SAMPLES",
    "DEFAULT_SCORING",
    "GENERALISING_FIELDS",
    "MIN_EVALUATION_SAMPLES",
    "SCORINGS",
    "IdentificationMethod",
    "MethodError",
    "check_evaluation_samples",
]

#: The scorings: the generalising method (held-out error of a regularised fit, the default)
#: and the paper's (training error, minimum-norm least squares).
SCORINGS = ("generalising", "paper")
#: The scoring of a method that names none.
DEFAULT_SCORING = "generalising"
#: Chromosomes of the generalising method are scored on at most this many training samples.
DEFAULT_EVALUATION_SAMPLES = 3000
#: An evaluation subset needs at least this many samples (two per regression row block).
MIN_EVALUATION_SAMPLES = 6
#: The fields of the generalising method only (the paper's method takes none of them).
GENERALISING_FIELDS = ("holdout", "regularisation", "lambdas", "structure", "evaluation_samples")


class MethodError(ValueError):
    """A method option that is not valid.

    Attributes:
        field: the option (``evaluation_samples``, ...).
        rule: which rule it breaks: ``"value"`` (a bad value), ``"generalising-only"`` (a
            generalising option given to the paper's method; ``fields`` lists them all) or
            ``"paper-method"`` (a generalising method with neither hold-out nor penalty).
        fields: the options concerned (``(field,)`` unless ``rule`` is
            ``"generalising-only"``).
    """

    RULES = ("value", "generalising-only", "paper-method")

    def __init__(
        self, field: str, message: str, *, rule: str = "value", fields: tuple[str, ...] = ()
    ) -> None:
        super().__init__(message)
        if rule not in self.RULES:
            raise ValueError(f"rule must be one of {list(self.RULES)}; got {rule!r}")
        self.field = field
        self.rule = rule
        self.fields = tuple(fields) or (field,)


def _generalising_only(fields: list[str]) -> MethodError:
    return MethodError(
        fields[0],
        f"{', '.join(fields)}: only with the generalising method",
        rule="generalising-only",
        fields=tuple(fields),
    )


def check_evaluation_samples(value: Any) -> int | None:
    """``value`` as an evaluation-subset size: an integer >= :data:`MIN_EVALUATION_SAMPLES`,
    or None (every sample).

    Raises:
        MethodError: anything else.
    """
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or value < MIN_EVALUATION_SAMPLES
    ):
        raise MethodError(
            "evaluation_samples",
            f"evaluation_samples must be an integer >= {MIN_EVALUATION_SAMPLES} or None (every "
            f"sample); got {shown(value)}",
        )
    return int(value)


@dataclass(frozen=True, kw_only=True)
class IdentificationMethod:
    """How chromosomes are scored (see the module docstring).

    Args:
        scoring: ``"generalising"`` (default) or ``"paper"``.
        holdout: the hold-out split of the training data (generalising; default
            :class:`HoldoutSplit`'s 8-fold blocked cross-validation); None: no hold-out, the
            strength chosen by GCV.
        regulariser: penalty and candidate strengths of the linear step (generalising;
            default smoothness over :data:`~problems.quadrotor.solve.DEFAULT_LAMBDAS`).
        structure: a :class:`StructureSearch` letting the chromosome choose the memberships
            (generalising), or None (5 memberships everywhere, as the paper).
        evaluation_samples: score chromosomes on an evenly spread subset of at most this many
            samples (generalising; default :data:`DEFAULT_EVALUATION_SAMPLES`), or None: every
            sample.

    Raises:
        MethodError: a field of the wrong type or out of range, a generalising field given to
            the paper's method, or a generalising method with neither hold-out nor penalty
            (that is the paper's method).
    """

    scoring: str = DEFAULT_SCORING
    holdout: HoldoutSplit | None = field(default_factory=HoldoutSplit)
    regulariser: Regulariser = field(default_factory=Regulariser)
    structure: StructureSearch | None = None
    evaluation_samples: int | None = DEFAULT_EVALUATION_SAMPLES

    def __post_init__(self) -> None:
        if self.scoring not in SCORINGS:
            raise MethodError(
                "method", f"method must be one of {list(SCORINGS)}; got {shown(self.scoring)}"
            )
        if self.holdout is not None and not isinstance(self.holdout, HoldoutSplit):
            raise MethodError(
                "holdout", f"holdout must be a HoldoutSplit or None; got {self.holdout!r}"
            )
        if not isinstance(self.regulariser, Regulariser):
            raise MethodError(
                "regularisation", f"regulariser must be a Regulariser; got {self.regulariser!r}"
            )
        if self.structure is not None and not isinstance(self.structure, StructureSearch):
            raise MethodError(
                "structure", f"structure must be a StructureSearch or None; got {self.structure!r}"
            )
        object.__setattr__(
            self, "evaluation_samples", check_evaluation_samples(self.evaluation_samples)
        )
        if self.scoring == "paper":
            used = [
                name
                for name, value in (
                    ("holdout", self.holdout),
                    ("regularisation", self.regulariser if self.regulariser.active else None),
                    ("structure", self.structure),
                    ("evaluation_samples", self.evaluation_samples),
                )
                if value is not None
            ]
            if used:
                raise _generalising_only(used)
        elif self.holdout is None and not self.regulariser.active:
            raise MethodError(
                "holdout",
                "no hold-out and no penalty is the paper's method: use the paper's scoring",
                rule="paper-method",
            )

    @classmethod
    def paper(cls) -> IdentificationMethod:
        """Nemes (2016): the training error, minimum-norm least squares, every sample."""
        return cls(
            scoring="paper",
            holdout=None,
            regulariser=Regulariser("none"),
            structure=None,
            evaluation_samples=None,
        )

    @classmethod
    def from_options(cls, scoring: str | None = None, **given: Any) -> IdentificationMethod:
        """The method of a command's options, each given only when the user set it.

        Args:
            scoring: ``"generalising"`` or ``"paper"``; None: :data:`DEFAULT_SCORING`.
            **given: any of ``holdout`` (a :class:`HoldoutSplit`, a ``KIND[:key=value,...]``
                text, or ``"none"``), ``regularisation`` (a penalty name), ``lambdas`` (the
                candidate strengths), ``structure`` (a :class:`StructureSearch` or its
                ``MIN-MAX`` text) and ``evaluation_samples`` (0: every sample).

        Raises:
            MethodError: an unknown option, a value out of range, or a generalising option
                with ``scoring="paper"`` (``field``: the first one).
        """
        scoring = DEFAULT_SCORING if scoring is None else scoring
        unknown = [k for k in given if k not in GENERALISING_FIELDS]
        if unknown:
            raise MethodError(
                unknown[0],
                f"unknown method option {unknown[0]!r}; valid are {list(GENERALISING_FIELDS)}",
            )
        if scoring == "paper":
            if given:
                raise _generalising_only(list(given))
            return cls.paper()
        kw: dict[str, Any] = {"scoring": scoring}
        if "holdout" in given:
            kw["holdout"] = _holdout(given["holdout"])
        if "regularisation" in given or "lambdas" in given:
            names = {"regularisation": "penalty", "lambdas": "lambdas"}
            try:
                kw["regulariser"] = Regulariser(**{names[k]: given[k] for k in names if k in given})
            except ValueError as exc:
                raise MethodError(
                    "lambdas" if "regularisation" not in given else "regularisation", str(exc)
                ) from None
        if "structure" in given:
            kw["structure"] = _structure(given["structure"])
        if "evaluation_samples" in given:
            n = given["evaluation_samples"]
            kw["evaluation_samples"] = None if (isinstance(n, int) and n == 0) else n
        return cls(**kw)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> IdentificationMethod:
        """From a TOML table (or :meth:`to_dict`): ``method`` and the options of
        :meth:`from_options`, ``holdout`` as a text or a table."""
        if not isinstance(d, Mapping):
            raise MethodError("method", f"the method table must be a table; got {d!r}")
        d = dict(d)
        scoring = d.pop("method", None)
        if isinstance(d.get("holdout"), Mapping):
            try:
                d["holdout"] = HoldoutSplit(**d["holdout"])
            except (TypeError, ValueError) as exc:
                raise MethodError("holdout", f"holdout table: {exc}") from None
        if "lambdas" in d:
            if isinstance(d["lambdas"], str) or not isinstance(d["lambdas"], list | tuple):
                raise MethodError(
                    "lambdas", f"lambdas must be a list of positive numbers; got {d['lambdas']!r}"
                )
            d["lambdas"] = tuple(d["lambdas"])
        return cls.from_options(scoring, **d)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-able; :meth:`from_dict` round-trips it."""
        if self.scoring == "paper":
            return {"method": "paper"}
        return {
            "method": self.scoring,
            "holdout": self.holdout.spec() if self.holdout is not None else "none",
            "regularisation": self.regulariser.penalty,
            "lambdas": [float(v) for v in self.regulariser.lambdas],
            **({"structure": self.structure.spec()} if self.structure is not None else {}),
            "evaluation_samples": self.evaluation_samples or 0,
        }

    def problem_options(self) -> dict[str, Any]:
        """The :class:`~problems.quadrotor.problem.QuadrotorProblem` keywords of this method."""
        return {
            "holdout": self.holdout,
            "regulariser": self.regulariser,
            "structure": self.structure,
            "evaluation_samples": self.evaluation_samples,
        }

    def describe(self) -> str:
        """One line: the scoring and its options."""
        if self.scoring == "paper":
            return "paper (training error, minimum-norm least squares)"
        split = self.holdout.spec() if self.holdout is not None else "none (GCV)"
        structure = f", memberships chosen in {self.structure.spec()}" if self.structure else ""
        return (
            f"generalising (holdout {split}, regularisation {self.regulariser.penalty}{structure})"
        )


def _holdout(value: Any) -> HoldoutSplit | None:
    if value is None or isinstance(value, HoldoutSplit):
        return value
    text = str(value)
    if text.strip().lower() == "none":
        return None
    try:
        return parse_holdout(text)
    except ValueError as exc:
        raise MethodError("holdout", str(exc)) from None


def _structure(value: Any) -> StructureSearch | None:
    if value is None or isinstance(value, StructureSearch):
        return value
    try:
        return StructureSearch.parse(str(value))
    except ValueError as exc:
        raise MethodError("structure", str(exc)) from None
