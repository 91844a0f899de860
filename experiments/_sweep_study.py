"""The sweep's study: its settings, opening it in its storage, and preparing it for a run.

A study records the settings it was made with (problem and its options, generations, budget,
GA seeds) and refuses to be continued with others; :func:`prepare_study` fails the trials a
killed driver or worker left RUNNING and enqueues the default configuration
(:func:`experiments._search_space.baseline_params`) as the study's first trial.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments._cli import UserError
from experiments._problems import ProblemSpec, problem_spec
from experiments._search_space import BASELINE_PRESET, baseline_params
from experiments._storage import is_url, make_storage
from experiments._trial_liveness import fail_stale_trials

__all__ = [
    "MAX_GA_SEEDS",
    "SweepSettings",
    "check_stored_data",
    "discard_study",
    "open_study",
    "prepare_study",
]

#: The most GA seeds a trial runs (each one is a whole GA run per trial).
MAX_GA_SEEDS = 1000


@dataclass(frozen=True)
class SweepSettings:
    """Everything a trial needs (plain, picklable data: it travels to Ray and process workers).

    Attributes:
        study_name: the Optuna study.
        storage: an Optuna storage URL, or a journal file path.
        problem: a :class:`~experiments._problems.ProblemSpec`, or a ``--problem`` name (made
            into its spec with default options).
        generations: generation cap per GA run.
        budget: evaluation budget per GA run (new unique genomes evaluated), enforced inside a
            generation by :class:`experiments._budget.BudgetedProblem`.
        ga_seeds: the GA seeds every trial is run with.
        seed: base seed of the samplers (seeded per trial from (seed, trial number)).
        multi_objective: minimise (score, wall seconds) instead of the score alone.
        prune: prune single-objective trials from per-generation reports (never the default
            configuration's trial, whose models are the reference of the test-window report).
        fail_trials: trial numbers that must raise (for testing the failure path only).
        faults: ``(kind, marker path)`` pairs of :mod:`experiments._faults` (for fault tests only).
    """

    study_name: str
    storage: str
    problem: ProblemSpec | str = "quadrotor"
    generations: int = 15
    budget: int = 300
    ga_seeds: tuple[int, ...] = (0, 1)
    seed: int = 0
    multi_objective: bool = False
    prune: bool = True
    fail_trials: tuple[int, ...] = ()
    faults: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not 1 <= len(self.ga_seeds) <= MAX_GA_SEEDS:
            raise ValueError(
                f"SweepSettings.ga_seeds must hold 1 to {MAX_GA_SEEDS} seeds, got "
                f"{len(self.ga_seeds)}"
            )
        if isinstance(self.problem, str):
            object.__setattr__(self, "problem", problem_spec(self.problem))
        elif not isinstance(self.problem, ProblemSpec):
            raise ValueError(
                f"SweepSettings.problem must be a ProblemSpec or a problem name; got "
                f"{type(self.problem).__name__}"
            )

    @property
    def spec(self) -> ProblemSpec:
        """The problem's spec (``problem`` after ``__post_init__``)."""
        return self.problem  # type: ignore[return-value]

    def fixed(self) -> dict[str, Any]:
        """What the study records and a later run must match (JSON-able)."""
        return {
            **self.spec.to_dict(),
            "generations": self.generations,
            "budget": self.budget,
            "ga_seeds": list(self.ga_seeds),
        }


def _pruner(settings: SweepSettings):
    import optuna

    if settings.multi_objective or not settings.prune:
        return optuna.pruners.NopPruner()
    from experiments._sweep_sampler import RANDOM_STARTUP

    # the steps are GA seeds (experiments._sweep_trials): a trial whose running mean after a
    # seed is worse than the median of the complete trials' at that seed stops there
    return optuna.pruners.MedianPruner(n_startup_trials=RANDOM_STARTUP, n_warmup_steps=0)


def open_study(settings: SweepSettings, create: bool = True, sampler=None, storage=None):
    """Open (or create) the study, checking that it was made with the same settings.

    ``storage`` is an Optuna storage from :func:`~experiments._storage.make_storage` (default:
    one for ``settings.storage``).

    Raises:
        UserError: the study has another number of objectives or other settings.
    """
    study, _ = _open(settings, create, storage, sampler)
    return study


def _open(settings: SweepSettings, create: bool, storage: Any, sampler: Any) -> tuple[Any, bool]:
    """``(study, whether this call created it)``, checked against the settings."""
    import optuna

    storage = make_storage(settings.storage) if storage is None else storage
    directions = ["minimize", "minimize"] if settings.multi_objective else ["minimize"]
    created = False
    if create:
        # created here or by another worker at the same moment: the storage decides atomically
        # (a unique study name), so exactly one of concurrent workers sees created = True
        try:
            study = optuna.create_study(
                study_name=settings.study_name,
                storage=storage,
                directions=directions,
                load_if_exists=False,
                sampler=sampler,
                pruner=_pruner(settings),
            )
            created = True
        except optuna.exceptions.DuplicatedStudyError:
            study = optuna.load_study(
                study_name=settings.study_name,
                storage=storage,
                sampler=sampler,
                pruner=_pruner(settings),
            )
    else:
        study = optuna.load_study(
            study_name=settings.study_name,
            storage=storage,
            sampler=sampler,
            pruner=_pruner(settings),
        )
    if len(study.directions) != len(directions):
        raise UserError(
            f"study {settings.study_name!r} has {len(study.directions)} objective(s); "
            f"--multi-objective {'asks for 2' if settings.multi_objective else 'is off (1)'}"
        )
    fixed = settings.fixed()
    stored = study.user_attrs.get("settings")
    if stored is None:
        study.set_user_attr("settings", fixed)
    elif stored != fixed:
        _refuse_changed_data(settings.study_name, stored, fixed)
        diff = "; ".join(
            f"{k} {_brief(stored.get(k))} stored, {_brief(v)} asked"
            for k, v in fixed.items()
            if stored.get(k) != v
        )
        raise UserError(
            f"study {settings.study_name!r} was created with different settings: {diff}; "
            "use another --study-name or the same settings"
        )
    return study, created


def _brief(value: Any, limit: int = 80) -> str:
    """``repr(value)``, or for a long one a summary: a list's length, first and last items
    (a mismatch error stays one short line whatever a study stored)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    if isinstance(value, list) and value:
        return f"[{_brief(value[0], 20)}, ..., {_brief(value[-1], 20)}] ({len(value)} items)"
    return text[: limit - 3] + "..."


def _refuse_changed_data(study_name: str, stored: Mapping, fixed: Mapping) -> None:
    """A one-line error when the file behind the study's ``--data`` path now holds other data."""
    before, now = stored.get("problem_options") or {}, fixed["problem_options"]
    if before.get("data_path") == now.get("data_path") is not None and before.get(
        "data_sha256"
    ) != now.get("data_sha256"):
        raise UserError(
            f"study {study_name!r} was run on other data behind --data {now['data_path']}: "
            f"SHA-256 of t, q, dq, ddq, tau {str(before.get('data_sha256'))[:12]} in the study, "
            f"{str(now.get('data_sha256'))[:12]} now; restore the file or use another --study-name"
        )


def check_stored_data(settings: SweepSettings) -> None:
    """Refuse a study whose ``--data`` path now holds other data, before any work on the data
    (the class search of data the study would refuse anyway); nothing is written.

    Raises:
        UserError: the study exists and recorded another digest for the same path.
    """
    if "data_path" not in settings.spec.options:
        return
    if not is_url(settings.storage) and not Path(settings.storage).exists():
        return  # no journal yet: no study (and none made here)
    storage = make_storage(settings.storage)
    try:
        study_id = storage.get_study_id_from_name(settings.study_name)
    except KeyError:
        return
    stored = storage.get_study_user_attrs(study_id).get("settings")
    if stored is not None:
        _refuse_changed_data(settings.study_name, stored, settings.fixed())


def discard_study(settings: SweepSettings) -> int | None:
    """Delete the study from its storage if it exists (a new study: the command's default).

    Returns:
        The number of trials it had, or None if there was no such study.
    """
    import optuna

    storage = make_storage(settings.storage)
    try:
        study_id = storage.get_study_id_from_name(settings.study_name)
    except KeyError:
        return None
    n = len(storage.get_all_trials(study_id, deepcopy=False))
    optuna.delete_study(study_name=settings.study_name, storage=storage)
    return n


def prepare_study(settings: SweepSettings, baseline: bool = True) -> list[str]:
    """Create the study (or check its stored settings), fail its stale RUNNING trials, and
    enqueue the default configuration when this call created the study.

    Args:
        settings: the sweep.
        baseline: enqueue the :data:`~experiments._search_space.BASELINE_PRESET` trial.

    Returns:
        One line per stale trial failed (see :func:`experiments._trial_liveness.fail_stale_trials`).
    """
    storage = make_storage(settings.storage)
    study, created = _open(settings, True, storage, None)
    lines = fail_stale_trials(study, storage)
    # only the worker that created the study enqueues it: several workers starting a new study
    # at once would otherwise each see no baseline trial and enqueue one
    if baseline and created:
        study.enqueue_trial(
            baseline_params(settings.spec), user_attrs={"baseline": BASELINE_PRESET}
        )
    return lines
