"""The excitation-design problem on the generic engine (issue 15, the paper's second open problem).

Nemes (2016) ends by asking for a trajectory that excites the inertia better. Here the GA
searches the amplitudes, frequencies and phases (and optionally a constant yaw rate) of a
sum-of-sines attitude excitation
(:class:`~problems.excitation.design.SineCodec`) for the information it gives the
identification at reference partitions (:mod:`problems.excitation.information`), subject to
limits on angles and rates and to the rotors being able to fly every sample
(:mod:`problems.excitation.assessment`). The constraints are reported to the engine as a
violation per genome (``EvaluationResult.violation``), which it ranks feasibility first
(:mod:`evo.constraints`, Deb 2000) whatever the ranker.

Objectives (all minimised; ``objectives`` chooses which, in order):

``"d-optimal"`` -> ``d_criterion``, ``"condition"`` -> ``log10_cond`` (the variance of the
consequents), ``"prediction"`` -> ``log10_prediction_error`` (the bias on representative flights
given by the user, :mod:`problems.excitation.prediction`; in the ``"greybox"`` model class the
grey-box's expected prediction error, :mod:`problems.excitation.greybox_error`),
``"uniform-ls"`` -> ``log10_ls_prediction_error`` (whatever the model class: the expected
prediction error under the noise of uniform cubic B-splines with constant consequents fitted by
least squares, the ``"bspline-ls"`` reference class at the reference strength
``REFERENCE_LAMBDA``, the benchmark's uniform + LS baseline).

The reference partitions are laid over the admissible angle box (see
:mod:`problems.excitation.assessment`), so a design must cover the box to get a well-posed
``A``. A candidate whose phi or theta amplitudes are all zero is a failed evaluation with that
reason (it cannot identify anything that depends on that angle).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from evo.problem import EvaluationResult, GenomeLayout
from problems.excitation.assessment import ExcitationAssessment, Vehicle, assess_motion
from problems.excitation.design import ExcitationLimits, SineCodec, SineExcitation
from problems.excitation.greybox_error import CLASS_CANDIDATES, greybox_error
from problems.excitation.information import (
    REFERENCE_CLASSES,
    REFERENCE_LAMBDA,
    REFERENCE_MEMBERSHIPS,
    ReferenceClass,
)
from problems.excitation.prediction import (
    FAILED_LOG10_ERROR,
    RepresentativeFlights,
    prediction_error,
)
from problems.quadrotor.fuzzy import check_memberships
from problems.quadrotor.solve import DEFAULT_LAMBDAS

__all__ = ["OBJECTIVES", "MODEL_CLASSES", "ExcitationProblem"]

#: Objective choices -> objective names.
OBJECTIVES = {
    "d-optimal": "d_criterion",
    "condition": "log10_cond",
    "prediction": "log10_prediction_error",
    "uniform-ls": "log10_ls_prediction_error",
}
#: Model classes: the reference classes, ``"greybox"`` (``experiments.identify``'s default
#: method: the rigid body plus a ridge-penalised correction) and ``"rigid-body"`` (its six
#: tensor entries alone); in these two the D-criterion and condition number are the smooth
#: class's and the prediction objective is the grey-box's expected error
#: (:data:`~problems.excitation.greybox_error.CLASS_CANDIDATES`).
MODEL_CLASSES = (*REFERENCE_CLASSES, *CLASS_CANDIDATES)


class ExcitationProblem:
    """Design a sum-of-sines attitude excitation (see the module docstring).

    Args:
        limits: duration, sampling, terms and the limits on angles, rates and frequencies.
        vehicle: inertias, mass, rotor mixer and optional rotor speed limit.
        objectives: names from :data:`OBJECTIVES`, in objective order.
        bits: bits per gene.
        lam: the penalty strength of the D-criterion (and of the prediction criterion's fit).
        memberships: of the reference partitions.
        representative: the flights the ``"prediction"`` objective predicts (required by it,
            refused without it).
        noise: the training torques' expected noise, as a fraction of a flight's torque RMS,
            for the ``"prediction"`` objective: its expected error under that noise at the
            strength of the identification's grid (``DEFAULT_LAMBDAS``) that predicts best, as
            the identification's cross-validation chooses one; 0: the bias alone, at ``lam``
            (the bias falls with the strength, so a choice would take the weakest).
        model_class: the reference class of every criterion, a name of
            :data:`~problems.excitation.information.REFERENCE_CLASSES`: ``"paper"`` (Zadeh,
            ``memberships`` per partition, the paper's structure) or ``"smooth"`` (the default
            identification's: cubic B-splines, 2 knots, every entry on phi and theta).
        score_infeasible: compute the prediction objective of candidates that violate a
            constraint; False gives them :data:`~problems.excitation.prediction.FAILED_LOG10_ERROR`
            instead (the engine ranks infeasible candidates by their violation alone, so the
            values do not matter to the search, and the criterion is the costly part).
    """

    def __init__(
        self,
        limits: ExcitationLimits | None = None,
        vehicle: Vehicle | None = None,
        objectives: Sequence[str] = ("d-optimal", "condition"),
        bits: int = 12,
        lam: float = REFERENCE_LAMBDA,
        memberships: int = REFERENCE_MEMBERSHIPS,
        representative: RepresentativeFlights | None = None,
        noise: float = 0.0,
        model_class: str = "paper",
        score_infeasible: bool = True,
    ) -> None:
        self.limits = limits or ExcitationLimits()
        self.vehicle = vehicle or Vehicle()
        objectives = tuple(objectives)
        unknown = [o for o in objectives if o not in OBJECTIVES]
        if not objectives or unknown or len(set(objectives)) != len(objectives):
            raise ValueError(
                f"objectives must be distinct names among {', '.join(OBJECTIVES)}; got "
                f"{list(objectives)}"
            )
        predicting = "prediction" in objectives or "uniform-ls" in objectives
        if predicting != (representative is not None):
            raise ValueError(
                "the prediction objective needs representative flights, and representative "
                "flights are only used by it (and by uniform-ls); got objectives "
                f"{list(objectives)} with{'' if representative is not None else 'out'} flights"
            )
        if not (isinstance(lam, int | float) and np.isfinite(lam) and lam > 0):
            raise ValueError(f"lam must be a positive number; got {lam!r}")
        if isinstance(noise, bool) or not (
            isinstance(noise, int | float) and np.isfinite(noise) and noise >= 0
        ):
            raise ValueError(f"noise must be a non-negative fraction; got {noise!r}")
        if noise > 0 and not predicting:
            raise ValueError(
                f"noise is only used by the prediction objective; got objectives {list(objectives)}"
            )
        self.noise = float(noise)
        self.score_infeasible = bool(score_infeasible)
        self.objectives = objectives
        self.objective_names = tuple(OBJECTIVES[o] for o in objectives)
        self.lam = float(lam)
        self.memberships = check_memberships(memberships)
        if model_class not in MODEL_CLASSES:
            raise ValueError(
                f"model_class must be one of {', '.join(MODEL_CLASSES)}; got {model_class!r}"
            )
        if model_class in CLASS_CANDIDATES and "prediction" in objectives and self.noise == 0:
            raise ValueError(
                f"the {model_class} class's prediction objective is the training noise's share of the "
                "error (a rigid vehicle's bias is zero): noise must be > 0; got 0"
            )
        self.model_class = model_class
        self.reference = (
            ReferenceClass("zadeh", self.memberships)
            if model_class == "paper"
            else REFERENCE_CLASSES["smooth" if model_class in CLASS_CANDIDATES else model_class]
        )
        self.codec = SineCodec(self.limits, bits)
        self.layout = GenomeLayout(self.codec.n_genes, bits)
        self.penalty = self.reference.penalty()
        self._ls_penalty = REFERENCE_CLASSES["bspline-ls"].penalty()
        self.representative = representative
        self._flight_torques = (
            None if representative is None else representative.torques(self.vehicle.params)
        )
        self.limits.times()  # refuse too many samples now, not in the first evaluation

    def excitation(self, genes: np.ndarray) -> SineExcitation:
        """The excitation of one gene vector."""
        return self.codec.excitation(genes)

    def assess(
        self, excitation: SineExcitation, motion: tuple | None = None
    ) -> ExcitationAssessment:
        """An excitation judged against this problem's limits and vehicle (``motion``: its
        ``excitation.motion()``, if already computed)."""
        q, dq, ddq = excitation.motion() if motion is None else motion
        return assess_motion(
            q,
            dq,
            ddq,
            self.limits,
            self.vehicle,
            self.penalty,
            self.lam,
            self.memberships,
            yaw_ramp=excitation.yaw_ramp() if excitation.yaw_rate else None,
            reference=self.reference,
        )

    def prediction(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> float:
        """``log10_prediction_error`` of the trajectory ``(q, dq, ddq)``, each ``(N, 3)``
        (:mod:`problems.excitation.prediction`)."""
        if self.representative is None:
            raise ValueError("this design problem has no representative flights")
        if self.model_class in CLASS_CANDIDATES:
            return greybox_error(
                q, dq, ddq, self.representative, self.vehicle.params, self.noise,
                CLASS_CANDIDATES[self.model_class],
            )  # fmt: skip
        return prediction_error(
            q,
            dq,
            ddq,
            self.representative,
            self.vehicle.params,
            self.penalty,
            self.lam,
            self.memberships,
            self._flight_torques,
            self.noise,
            DEFAULT_LAMBDAS if self.noise > 0 else None,
            self.reference,
        )

    def ls_prediction(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> float:
        """``log10_ls_prediction_error`` of the trajectory ``(q, dq, ddq)``: the ``"bspline-ls"``
        class's expected error at ``lam`` under the noise (module docstring)."""
        if self.representative is None:
            raise ValueError("this design problem has no representative flights")
        return prediction_error(
            q, dq, ddq, self.representative, self.vehicle.params, self._ls_penalty, self.lam,
            flight_torques=self._flight_torques, noise=self.noise,
            reference=REFERENCE_CLASSES["bspline-ls"],
        )  # fmt: skip

    def fingerprint(self) -> dict[str, Any]:
        """What a checkpoint must match: limits, vehicle, objectives and criterion settings."""
        return {
            "limits": self.limits.to_dict(),
            "vehicle": self.vehicle.to_dict(),
            "objectives": list(self.objectives),
            "lam": self.lam,
            "memberships": self.memberships,
            **(
                {"representative": self.representative.digest()}
                if self.representative is not None
                else {}
            ),
            **({"noise": self.noise} if self.noise > 0 else {}),
            **({"model_class": self.model_class} if self.model_class != "paper" else {}),
        }

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        """Objectives ``(B, M)`` and constraint violations ``(B,)`` of genes ``(B, n_genes)``."""
        genes = np.asarray(genes, dtype=np.int64)
        b = genes.shape[0]
        objectives = np.full((b, len(self.objectives)), np.nan)
        violation = np.zeros(b)
        failed = np.zeros(b, dtype=bool)
        reasons = [""] * b
        for j in range(b):  # one trajectory, one regression matrix and one SVD per genome
            excitation = self.excitation(genes[j])
            if not (excitation.amplitudes[:2].sum(axis=1) > 0).all():
                failed[j] = True
                reasons[j] = "phi or theta is constant (all its amplitudes are 0)"
                continue
            motion = excitation.motion()
            a = self.assess(excitation, motion)
            values = a.information.to_dict()
            scored = self.score_infeasible or a.violation == 0
            if "prediction" in self.objectives:
                values["log10_prediction_error"] = (
                    self.prediction(*motion) if scored else FAILED_LOG10_ERROR
                )
            if "uniform-ls" in self.objectives:
                values["log10_ls_prediction_error"] = (
                    self.ls_prediction(*motion) if scored else FAILED_LOG10_ERROR
                )
            objectives[j] = [values[name] for name in self.objective_names]
            violation[j] = a.violation
        return EvaluationResult(
            objectives=objectives, failed=failed, reasons=reasons, violation=violation
        )

    def __repr__(self) -> str:
        return (
            f"ExcitationProblem(terms={self.limits.terms}, duration={self.limits.duration:g}, "
            f"dt={self.limits.dt:g}, objectives={list(self.objectives)})"
        )
