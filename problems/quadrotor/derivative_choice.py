"""Derivative estimation chosen from the data, and the noise floor of a log (issue 13, items 2, 4).

Each candidate setting (:func:`problems.quadrotor.physics.derivatives.candidate_settings`) turns the log
into a data set (:func:`problems.quadrotor.physics.flightlog.derive_log`); it is scored by how well that
data set's torques are *predicted*: uniform fuzzy partitions, the smoothness-regularised least
squares of the generalising method, blocked cross-validation (every time block predicted by the
fit on the others, :class:`~problems.quadrotor.scoring.holdout.HoldoutSplit`). A window too short leaves
the attitude noise in the accelerations, one too long flattens the motion; both raise the
held-out torque error, while the measured torques (the target) are the same for every candidate.
All candidates are scored on the same log rows (those every candidate has an estimate for),
decimated alike. The lowest mean square held-out error wins. It is cheap: one linear fit per
candidate, no GA.

:func:`noise_floor` estimates the measurement noise of a log from high-order differences at the
full sampling rate (:func:`~problems.quadrotor.physics.derivatives.difference_noise_std`): the attitude
noise [rad] and the torque noise [N m], and from the latter the relative RMS torque error no
fit can beat on the training data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from problems.quadrotor.fuzzy.genes import uniform_genes
from problems.quadrotor.physics.data import DatasetError
from problems.quadrotor.physics.derivatives import (
    DerivativeSettings,
    candidate_settings,
    difference_noise_std,
    sampling_interval,
)
from problems.quadrotor.physics.flightlog import (
    DerivedLog,
    Mixer,
    decimation_step,
    derive_log,
    log_content,
    log_times,
)
from problems.quadrotor.scoring.generalising import SplitData, evaluate_generalising
from problems.quadrotor.scoring.holdout import HoldoutSplit
from problems.quadrotor.solve.regularisation import Regulariser

__all__ = [
    "DerivativeChoice",
    "NoiseFloor",
    "choose_derivatives",
    "score_derived",
    "noise_floor",
    "noise_summary",
    "prepare_log",
    "NOISE_FLOOR_FACTOR",
]


@dataclass(frozen=True)
class DerivativeChoice:
    """The outcome of :func:`choose_derivatives`.

    Attributes:
        settings: the chosen settings.
        chosen_by: ``"cross-validation"`` (automatic) or ``"given"``.
        scores: ``{spec: held-out relative RMS torque error}`` per candidate (empty if given).
    """

    settings: DerivativeSettings
    chosen_by: str
    scores: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return {
            "spec": self.settings.spec(),
            **self.settings.to_dict(),
            "chosen_by": self.chosen_by,
            "candidates": dict(self.scores),
        }


def score_derived(
    derived: DerivedLog,
    index: np.ndarray,
    holdout: HoldoutSplit | None = None,
    memberships: int = 5,
) -> float:
    """Held-out relative RMS torque error of uniform partitions on the log rows ``index``.

    The consequents are fitted by the smoothness-regularised least squares (strength chosen by
    the same cross-validation) on all blocks but one, and predict the held-out block (by the
    normal equations, :mod:`problems.quadrotor.solve.normal_equations`).
    """
    rows = derived.rows(index)
    t, q, dq, ddq, tau = rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:13]
    data = SplitData(
        t, q, dq, ddq, tau, holdout or HoldoutSplit(), Regulariser("smooth"), memberships
    )
    genes = uniform_genes(data.full.n_partitions, memberships)
    ev = evaluate_generalising(genes, data, refine=False)
    y = data.full.y
    return float(np.sqrt(ev.objectives[0] * y.size) / np.linalg.norm(y))


def choose_derivatives(
    log: pd.DataFrame,
    mixer: Mixer | None = None,
    max_samples: int | None = 500,
    candidates: list[DerivativeSettings] | None = None,
    source: str = "log",
) -> DerivativeChoice:
    """Choose the derivative estimation of a log by cross-validated torque-fit error.

    Args:
        log: a log-form table (:mod:`problems.quadrotor.physics.flightlog`).
        mixer: the rotor mixer for rotor-speed logs.
        max_samples: the candidates are scored on at most this many samples (decimated alike).
        candidates: settings to choose from; default :func:`candidate_settings` of the log
            (smoothing splines only for irregular sampling).
        source: the log's name, for messages.

    Returns:
        The :class:`DerivativeChoice` (chosen settings and every candidate's score).

    Raises:
        DatasetError: a malformed log (names the column or row).
        ValueError: no candidate could be applied (e.g. a log too short for any window).
    """
    log_content(log, source)  # a malformed log is named before any candidate is tried
    t = log_times(log, source)
    if candidates is None:
        candidates = candidate_settings(len(t), sampling_interval(t))
    derived = {}
    for setting in candidates:
        try:
            derived[setting] = derive_log(log, setting, mixer, source)
        except DatasetError:
            raise  # the log itself is wrong (a NaN cell, a quaternion's norm...): say why
        except ValueError:
            continue  # a window longer than the log; irregular sampling for savgol
    if not derived:
        raise ValueError(
            f"{source}: no derivative estimation applies to {len(t)} samples (tried "
            + ", ".join(s.spec() for s in candidates)
            + ")"
        )
    common = None
    for d in derived.values():
        common = d.index if common is None else np.intersect1d(common, d.index)
    common = common[:: decimation_step(common.size, max_samples)]
    scores = {}
    for setting, d in derived.items():
        try:
            scores[setting] = score_derived(d, common)
        except ValueError:
            scores[setting] = np.inf
    best = min(scores, key=lambda s: scores[s])
    return DerivativeChoice(best, "cross-validation", {s.spec(): v for s, v in scores.items()})


@dataclass(frozen=True)
class NoiseFloor:
    """The measurement noise of a log, estimated from high-order differences.

    Attributes:
        angle_std: ``(3,)`` attitude noise per Euler angle [rad] (None when the attitude is not
            the only source of the derivatives, i.e. for data sets with exact derivatives).
        torque_std: ``(3,)`` generalised torque noise per component [N m].
        relative_rms: the relative RMS torque error of the noise alone on the training torques:
            no fit can beat it on the training data.
    """

    angle_std: tuple[float, float, float] | None
    torque_std: tuple[float, float, float]
    relative_rms: float

    def to_dict(self) -> dict:
        """JSON-able fields."""
        return {
            "angle_std": None if self.angle_std is None else list(self.angle_std),
            "torque_std": list(self.torque_std),
            "relative_rms": self.relative_rms,
        }


def noise_floor(
    q: np.ndarray | None, tau: np.ndarray, training_tau: np.ndarray | None = None
) -> NoiseFloor:
    """Estimate the attitude and torque noise of densely sampled ``q`` and ``tau`` ``(N, 3)``.

    ``training_tau`` (default ``tau``) are the torques the floor is relative to.
    """
    torque_std = difference_noise_std(tau)
    ref = tau if training_tau is None else training_tau
    rms = float(np.sqrt(np.mean(np.sum(ref**2, axis=1))))
    relative = float(np.sqrt(np.sum(torque_std**2)) / rms) if rms > 0 else float("nan")
    angle = None if q is None else tuple(map(float, difference_noise_std(q)))
    return NoiseFloor(angle, tuple(map(float, torque_std)), relative)  # type: ignore[arg-type]


#: The held-out error counts as at the noise floor up to this factor above it.
NOISE_FLOOR_FACTOR = 1.1


def noise_summary(noise: dict | None, selection: dict | None) -> dict | None:
    """The estimated noise of a log (:meth:`NoiseFloor.to_dict`), and whether the selection
    step's held-out error (its ``relative_rms``) has reached it; None without a noise estimate.

    Adds ``held_out_over_floor`` (None without a held-out error or a floor) and ``reached``
    (held-out error at most :data:`NOISE_FLOOR_FACTOR` times the floor).
    """
    if noise is None:
        return None
    out = dict(noise)
    held = (selection or {}).get("relative_rms")
    floor = out["relative_rms"]
    out["held_out_over_floor"] = held / floor if held is not None and floor > 0 else None
    out["reached"] = bool(held is not None and held <= NOISE_FLOOR_FACTOR * floor)
    return out


def prepare_log(
    log: pd.DataFrame,
    settings: DerivativeSettings,
    mixer: Mixer | None = None,
    max_samples: int | None = 500,
    source: str = "log",
) -> tuple[pd.DataFrame, DerivativeChoice, NoiseFloor]:
    """A log as a data set: derivatives chosen (``"auto"``) or given, decimated, noise estimated.

    Returns:
        ``(dataset, choice, noise)``: the data set (``attrs["derivatives"]`` as
        :meth:`~problems.quadrotor.physics.flightlog.DerivedLog.to_dataset` writes it, the log's other
        ``attrs`` kept), the choice and the noise floor (estimated at the full sampling rate).
    """
    if settings.method == "auto":
        choice = choose_derivatives(log, mixer, max_samples, source=source)
    else:
        choice = DerivativeChoice(settings, "given")
    derived = derive_log(log, choice.settings, mixer, source)
    dataset = derived.to_dataset(max_samples, source)
    dataset.attrs = {**log.attrs, **dataset.attrs}
    # the attitude noise is what the derivative estimation removes (none with logged rates)
    q_raw = derived.q_measured if derived.content.rates is None else None
    noise = noise_floor(q_raw, derived.tau, dataset[["tau_phi", "tau_theta", "tau_psi"]].to_numpy())
    return dataset, choice, noise
