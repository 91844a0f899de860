"""``python -m experiments.sweep``: an Optuna study over the GA's own hyperparameters.

Each trial samples a GA configuration (ranker, islands, migration, crossover, mutation, selection
pressure, generation gap, insertion rate, and the problem's local refinement), runs the GA on the
problem (the paper's quadrotor identification by default) for each of a few fixed GA seeds within a
fixed evaluation budget, and returns the mean score over the seeds: ``log10`` of the best MSE for the
quadrotor (see :mod:`experiments._problems`). The same GA seeds are used in every trial (common
random numbers), so two trials differ only by their hyperparameters.

Trials run in parallel: one task per trial (Ray tasks by default, or local processes, or one
after the other), ``--workers`` at a time; each task opens the study in the storage and runs its
trial, with the sampler reseeded from (seed, trial number). Storage: by default an Optuna journal file,
``results/sweep/<study>/journal.log``: no server, safe for several processes on one machine, and
several times cheaper per trial than SQLite. ``--storage URL`` takes any Optuna storage URL
(PostgreSQL for workers on several machines). Re-running the same command adds ``--trials`` trials
to the same study. A trial that raises is recorded as FAIL (with the error in its user attributes)
and the study goes on. Single-objective studies prune unpromising trials from per-generation reports.

Outputs in ``<out>/<study>/``: ``trials.parquet`` (one row per trial), ``best.json``,
``importances.csv`` and the figures ``history.png`` and ``importances.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
import uuid
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments._budget import BudgetedProblem
from experiments._cli import (
    ArgumentParser,
    UserError,
    existing_file,
    non_negative_int,
    positive_float,
    positive_int,
    run_main,
)
from experiments._faults import FAULT_KINDS, inject_faults
from experiments._parallel import map_tasks
from experiments._problems import PROBLEM_NAMES, make_problem, score, score_name
from experiments._results import (
    atomic_write_figure,
    atomic_write_json,
    atomic_write_parquet,
    atomic_write_text,
)
from experiments._storage import is_url, make_storage, redact_url
from experiments._trial_liveness import fail_stale_trials, heartbeat, this_process, trial_id

__all__ = [
    "SweepSettings",
    "suggest",
    "run_sweep",
    "run_trial",
    "open_study",
    "write_outputs",
    "redact_url",
    "make_storage",
    "prepare_study",
    "main",
]

DEFAULT_OUT = Path("results") / "sweep"


# --------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class SweepSettings:
    """Everything a trial needs (plain, picklable data: it travels to Ray and process workers).

    Attributes:
        study_name: the Optuna study.
        storage: an Optuna storage URL, or a journal file path.
        problem: a name in :data:`experiments._problems.PROBLEM_NAMES`.
        generations: generation cap per GA run.
        budget: evaluation budget per GA run (new unique genomes evaluated), enforced inside a
            generation by :class:`experiments._budget.BudgetedProblem`.
        ga_seeds: the GA seeds every trial is run with.
        seed: base seed of the samplers (reseeded per trial from (seed, trial number)).
        multi_objective: minimise (score, wall seconds) instead of the score alone.
        prune: prune single-objective trials from per-generation reports.
        problem_options: fixed options of the problem (e.g. ``{"dt": 0.01}``).
        fail_trials: trial numbers that must raise (for testing the failure path only).
        faults: ``(kind, marker path)`` pairs of :mod:`experiments._faults` (for fault tests only).
    """

    study_name: str
    storage: str
    problem: str = "quadrotor"
    generations: int = 15
    budget: int = 300
    ga_seeds: tuple[int, ...] = (0, 1)
    seed: int = 0
    multi_objective: bool = False
    prune: bool = True
    problem_options: Mapping[str, Any] = field(default_factory=dict)
    fail_trials: tuple[int, ...] = ()
    faults: tuple[tuple[str, str], ...] = ()


# --------------------------------------------------------------------------- search space


def suggest(trial, problem: str) -> tuple[Any, dict]:
    """Sample a GA configuration and the problem's tunable options from ``trial``.

    Returns:
        ``(GAConfig, problem_options)``.
    """
    from evo.config import GAConfig, MigrationConfig

    islands = trial.suggest_int("islands", 1, 6)
    island_size = trial.suggest_int("island_size", 10, 40, step=5)
    ranker = trial.suggest_categorical("ranker", ["quantity", "block", "slice", "weighted-sum"])
    crossover = trial.suggest_categorical("crossover", ["single-point", "two-point", "uniform"])
    crossover_rate = trial.suggest_float("crossover_rate", 0.5, 1.0)
    individual_rate = trial.suggest_float("mutation_individual_rate", 0.01, 0.5, log=True)
    bit_rate = trial.suggest_float("mutation_bit_rate", 0.001, 0.1, log=True)
    pressure = trial.suggest_float("selection_pressure", 1.0, 2.0)
    gap = trial.suggest_float("generation_gap", 0.5, 1.0)
    insertion = trial.suggest_float("insertion_rate", 0.5, 1.0)
    if islands > 1:
        migration = MigrationConfig(
            rate=trial.suggest_float("migration_rate", 0.0, 0.4),
            interval=trial.suggest_int("migration_interval", 1, 20),
            topology=trial.suggest_categorical(
                "migration_topology", ["complete", "ring", "neighbourhood"]
            ),
        )
    else:
        migration = MigrationConfig(rate=0, interval=0)
    config = GAConfig(
        islands=islands,
        island_size=island_size,
        ranker=ranker,
        crossover=crossover,
        crossover_rate=crossover_rate,
        mutation="paper",
        mutation_params={"individual_rate": individual_rate, "bit_rate": bit_rate},
        selection_pressure=pressure,
        generation_gap=gap,
        insertion_rate=insertion,
        migration=migration,
    )
    options: dict = {}
    if problem == "quadrotor":
        refine = trial.suggest_categorical("refine", [True, False])
        options["refine"] = refine
        if refine:
            options["max_nfev"] = trial.suggest_int("max_nfev", 1, 16, log=True)
    return config, options


# --------------------------------------------------------------------------- one trial


def _objective(settings: SweepSettings) -> Callable:
    import optuna

    import evo
    from evo.config import Termination

    def objective(trial):
        if trial.number in settings.fail_trials:
            raise RuntimeError(f"trial {trial.number} was asked to fail (fail_trials)")
        config, options = suggest(trial, settings.problem)
        trial.set_user_attr("config", config.to_dict())
        inject_faults(settings.faults, trial)
        problem = make_problem(settings.problem, {**settings.problem_options, **options})
        termination = Termination(generations=settings.generations, max_evaluations=settings.budget)
        scores, start = [], time.perf_counter()
        pruning = settings.prune and not settings.multi_objective
        for k, ga_seed in enumerate(settings.ga_seeds):
            offset = k * (settings.generations + 1)

            def report(gen_report, offset=offset, ga_seed=ga_seed):
                value = score(settings.problem, problem, gen_report.front_objectives)
                if math.isfinite(value):
                    trial.report(value, offset + int(gen_report.generation))
                    if trial.should_prune():
                        raise optuna.TrialPruned(
                            f"pruned at seed {ga_seed}, generation {gen_report.generation}"
                        )
                return None

            callbacks = [report] if pruning else []
            budgeted = BudgetedProblem(problem, settings.budget)
            with warnings.catch_warnings():  # genomes over the budget are failed on purpose
                warnings.filterwarnings(
                    "ignore", message=".*over the evaluation budget", category=RuntimeWarning
                )
                result = evo.run(
                    problem=budgeted,
                    config=config,
                    termination=termination,
                    seed=ga_seed,
                    callbacks=callbacks,
                )
            scores.append(score(settings.problem, problem, result.front_objectives))
            trial.set_user_attr(f"evaluations_seed{ga_seed}", int(budgeted.used))
        wall = time.perf_counter() - start
        trial.set_user_attr("scores", [float(s) for s in scores])
        trial.set_user_attr("wall_seconds", wall)
        value = float(np.mean(scores))
        if settings.multi_objective:
            return value, wall
        return value

    return objective


def open_study(settings: SweepSettings, create: bool = True, sampler=None, storage=None):
    """Open (or create) the study, checking that it was made for the same problem.

    ``storage`` is an Optuna storage from :func:`make_storage` (default: one for
    ``settings.storage``).
    """
    import optuna

    storage = make_storage(settings.storage) if storage is None else storage
    directions = ["minimize", "minimize"] if settings.multi_objective else ["minimize"]
    if create:
        study = optuna.create_study(
            study_name=settings.study_name,
            storage=storage,
            directions=directions,
            load_if_exists=True,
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
    fixed = {
        "problem": settings.problem,
        "problem_options": dict(settings.problem_options),
        "generations": settings.generations,
        "budget": settings.budget,
        "ga_seeds": list(settings.ga_seeds),
    }
    stored = study.user_attrs.get("settings")
    if stored is None:
        study.set_user_attr("settings", fixed)
    elif stored != fixed:
        _refuse_changed_data(settings.study_name, stored, fixed)
        diff = {k: (stored.get(k), v) for k, v in fixed.items() if stored.get(k) != v}
        raise UserError(
            f"study {settings.study_name!r} was created with different settings "
            f"(stored, asked): {diff}; use another --study-name or the same settings"
        )
    return study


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


def _pruner(settings: SweepSettings):
    import optuna

    if settings.multi_objective or not settings.prune:
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=3)


def _trial_seed(base: int, number: int) -> int:
    return int(np.random.SeedSequence([base, number]).generate_state(1)[0])


def make_sampler(settings: SweepSettings):
    """A sampler whose random stream is reseeded from (seed, trial number) before every trial.

    Trial numbers are unique across all workers of a study (the storage assigns them), so workers
    on any number of processes or machines never propose identical parameters, and what a trial
    draws does not depend on which worker runs it (TPE's model still depends on which trials had
    finished when the trial started, as in any asynchronous parallel study).
    """
    import optuna

    base = optuna.samplers.NSGAIISampler if settings.multi_objective else optuna.samplers.TPESampler
    kwargs = (
        {"population_size": 8}
        if settings.multi_objective
        else {"n_startup_trials": 6, "multivariate": True, "constant_liar": True}
    )

    class TrialSeededSampler(base):
        def before_trial(self, study, trial):
            seed = _trial_seed(settings.seed, trial.number)
            self._rng.rng.seed(seed)
            self._random_sampler._rng.rng.seed(seed)
            super().before_trial(study, trial)

    sampler = TrialSeededSampler(seed=settings.seed, **kwargs)
    if not hasattr(sampler, "_rng") or not hasattr(sampler._random_sampler, "_rng"):
        raise RuntimeError(  # pragma: no cover - guards against an Optuna internals change
            f"this Optuna version ({optuna.__version__}) does not expose the sampler random "
            "state that per-trial seeding needs"
        )
    return sampler


def run_trial(settings: SweepSettings, task: int, run_id: str = "") -> str:
    """Task entry point: open the study, run one trial, return a one-line report of it.

    The command submits one task per trial and lets the backend run ``--workers`` of them at a
    time, so a slow trial never leaves another worker idle. A task is idempotent: its trial
    carries the key ``<run_id>/<task>`` (user attribute ``task_key``), so when a backend re-runs
    the task because its worker process died, the re-run finds that trial and evaluates the
    *same* trial again (same number, same parameters) instead of asking for a new one; a trial
    that had already finished is only reported.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = make_storage(settings.storage)
    sampler = make_sampler(settings)
    study = open_study(settings, create=False, sampler=sampler, storage=storage)
    key = f"{run_id}/{task}" if run_id else ""
    earlier = [
        t for t in study.get_trials(deepcopy=False) if key and t.user_attrs.get("task_key") == key
    ]
    if earlier and earlier[-1].state.is_finished():
        return _trial_line(earlier[-1])
    if earlier:  # RUNNING: the process that ran this task died, and the backend re-ran it
        sampler.before_trial(study, earlier[-1])
        number = earlier[-1].number
        trial = optuna.trial.Trial(study, trial_id(storage, study, number))
        attempts = int(earlier[-1].user_attrs.get("attempts", 1)) + 1
    else:
        trial = study.ask()
        attempts = 1
    process = this_process()
    trial.set_user_attr("task", task)
    trial.set_user_attr("task_key", key)
    trial.set_user_attr("worker", f"{process['host']}:{process['pid']}")
    trial.set_user_attr("worker_process", process)
    trial.set_user_attr("attempts", attempts)
    objective = _objective(settings)
    with heartbeat(storage, trial_id(storage, study, trial.number)):
        try:
            value = objective(trial)
        except optuna.TrialPruned:
            study.tell(trial, state=optuna.trial.TrialState.PRUNED)
        except Exception as exc:  # noqa: BLE001 - a failing trial is recorded, the study goes on
            trial.set_user_attr("error", f"{type(exc).__name__}: {exc}")
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
        except BaseException as exc:  # KeyboardInterrupt, SystemExit: record why, then stop
            trial.set_user_attr("error", f"interrupted ({type(exc).__name__}) before it finished")
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            raise
        else:
            study.tell(trial, value)
    return _trial_line(study.trials[trial.number])  # a study's trials are listed by number


def _trial_line(trial) -> str:
    value = "" if trial.values is None else f" value {', '.join(f'{v:.4g}' for v in trial.values)}"
    error = f" ({trial.user_attrs['error']})" if "error" in trial.user_attrs else ""
    seconds = trial.duration.total_seconds() if trial.duration else float("nan")
    where = trial.user_attrs.get("worker", "?")
    return f"trial {trial.number} ({where}): {trial.state.name}{value}{error} in {seconds:.1f} s"


def prepare_study(settings: SweepSettings) -> list[str]:
    """Create the study (or check its stored settings) and fail its stale RUNNING trials.

    Returns:
        One line per stale trial failed (see :func:`experiments._trial_liveness.fail_stale_trials`).
    """
    storage = make_storage(settings.storage)
    study = open_study(settings, create=True, storage=storage)
    return fail_stale_trials(study, storage)


def run_tasks(
    settings: SweepSettings,
    trials: int,
    workers: int = 2,
    backend: str = "ray",
    address: str | None = None,
    verbose: bool = False,
) -> None:
    """Run ``trials`` trial tasks, ``workers`` at a time, on an already prepared study.

    If the run is interrupted (Ctrl-C, SIGTERM) or a backend gives up, the trials this run left
    RUNNING are marked FAIL with the reason before the exception propagates, so the study holds
    no trial that nothing is running.
    """
    if trials == 0:
        return
    run_id = uuid.uuid4().hex[:12]
    calls = [(settings, k, run_id) for k in range(trials)]
    try:
        map_tasks(
            run_trial,
            calls,
            backend,
            workers=max(1, min(workers, trials)),
            address=address,
            on_result=lambda _i, line: print(line, flush=True) if verbose else None,
        )
    except BaseException as exc:
        why = "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped"
        reason = f"the sweep was {why} ({type(exc).__name__}: {exc})".replace(": )", ")")
        for line in _fail_unfinished(settings, run_id, reason):
            print(line, file=sys.stderr, flush=True)
        raise


def _fail_unfinished(settings: SweepSettings, run_id: str, reason: str) -> list[str]:
    import optuna

    storage = make_storage(settings.storage)
    study = open_study(settings, create=False, storage=storage)
    lines = []
    running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for t in running:
        if str(t.user_attrs.get("task_key", "")).startswith(f"{run_id}/"):
            storage.set_trial_user_attr(trial_id(storage, study, t.number), "error", reason)
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            lines.append(f"trial {t.number}: marked FAIL ({reason})")
    return lines


def run_sweep(
    settings: SweepSettings,
    trials: int,
    workers: int = 2,
    backend: str = "ray",
    address: str | None = None,
    verbose: bool = False,
) -> Any:
    """Add ``trials`` trials to the study, ``workers`` at a time; returns the study.

    Stale RUNNING trials left by a killed driver or worker are failed first (their lines go to
    stderr). With ``verbose``, a line per trial is printed as it finishes.
    """
    for line in prepare_study(settings):
        print(line, file=sys.stderr, flush=True)
    run_tasks(settings, trials, workers, backend, address, verbose)
    return open_study(settings, create=False)


# --------------------------------------------------------------------------- outputs


def write_outputs(study, out_dir: Path, settings: SweepSettings) -> dict:
    """Write trials.parquet, best.json, importances.csv and the figures; returns best.json's dict."""
    import optuna
    import pandas as pd

    out_dir.mkdir(parents=True, exist_ok=True)
    df = study.trials_dataframe(
        attrs=(
            "number",
            "values" if settings.multi_objective else "value",
            "state",
            "params",
            "datetime_start",
            "datetime_complete",
            "duration",
            "user_attrs",
        )
    )
    for col in df.columns:
        if df[col].dtype == object:
            df[col] = df[col].map(
                lambda v: v if v is None or isinstance(v, str) else json.dumps(v, default=str)
            )
    if "duration" in df.columns:
        # (a column of None when no trial has finished yet)
        df["duration"] = pd.to_timedelta(df["duration"]).dt.total_seconds()
    atomic_write_parquet(df, out_dir / "trials.parquet")

    states = {s.name: 0 for s in optuna.trial.TrialState}
    running = []
    for t in study.trials:
        if t.state == optuna.trial.TrialState.RUNNING:  # not a result: never counted
            running.append(t.number)
        else:
            states[t.state.name] += 1
    best: dict[str, Any] = {
        "study_name": settings.study_name,
        "storage": redact_url(settings.storage),
        "problem": settings.problem,
        "score": score_name(settings.problem),
        "generations": settings.generations,
        "budget": settings.budget,
        "ga_seeds": list(settings.ga_seeds),
        "n_trials": sum(states.values()),
        "states": {k: v for k, v in states.items() if v},
    }
    if running:  # trials of a concurrent sweep still running (stale ones were failed first)
        best["running_trials_not_counted"] = running
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if settings.multi_objective:
        best["best_trials"] = [
            {
                "number": t.number,
                "values": t.values,
                "params": t.params,
                "config": t.user_attrs.get("config"),
            }
            for t in study.best_trials
        ]
    elif complete:
        b = study.best_trial
        best.update(
            best_trial=b.number,
            best_value=b.value,
            best_params=b.params,
            best_config=b.user_attrs.get("config"),
            best_scores=b.user_attrs.get("scores"),
        )
    importances: dict[str, float] = {}
    if len(complete) >= 3 and not settings.multi_objective:
        try:
            with warnings.catch_warnings():  # "importances will be equal" on tiny studies
                warnings.simplefilter("ignore", UserWarning)
                importances = optuna.importance.get_param_importances(
                    study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
                )
        except Exception as exc:  # noqa: BLE001 - importances are optional; say why they are missing
            best["importances_error"] = f"{type(exc).__name__}: {exc}"
    lines = ["parameter,importance"] + [f"{k},{v:.6g}" for k, v in importances.items()]
    atomic_write_text("\n".join(lines) + "\n", out_dir / "importances.csv")
    best["importances"] = importances
    atomic_write_json(best, out_dir / "best.json")
    _plots(study, out_dir, importances, settings)
    return best


def _plots(study, out_dir: Path, importances: Mapping[str, float], settings) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna

    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    fig, ax = plt.subplots(figsize=(6, 4))
    if complete:
        x = [t.number for t in complete]
        y = [t.values[0] for t in complete]
        ax.plot(x, y, "o", label="trial")
        ax.plot(x, np.minimum.accumulate(y), "-", label="best so far")
        ax.legend()
    ax.set_xlabel("trial")
    ax.set_ylabel(score_name(settings.problem))
    ax.set_title(f"optimisation history: {settings.study_name}")
    fig.tight_layout()
    atomic_write_figure(fig, out_dir / "history.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    names = list(importances)[::-1]
    ax.barh(names, [importances[n] for n in names])
    ax.set_xlabel("importance (PED-ANOVA)")
    ax.set_title("hyperparameter importance")
    fig.tight_layout()
    atomic_write_figure(fig, out_dir / "importances.png")
    plt.close("all")


# --------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m experiments.sweep",
        description=(
            "Optuna study over the GA's hyperparameters. Each trial runs the GA for each GA seed "
            "within an evaluation budget and scores the mean log10 best MSE (quadrotor) or log10 "
            "hypervolume gap (benchmarks). Re-running the same command adds trials to the study."
        ),
    )
    p.add_argument(
        "--problem", choices=PROBLEM_NAMES, default="quadrotor", help="problem the GA is tuned on"
    )
    p.add_argument(
        "--trials", type=non_negative_int, default=10, help="trials to add to the study in this run"
    )
    p.add_argument(
        "--generations", type=positive_int, default=15, help="generation cap of each GA run"
    )
    p.add_argument(
        "--budget",
        type=positive_int,
        default=300,
        help="evaluation budget of each GA run (new unique genomes), enforced inside a "
        "generation: genomes past it count as failed evaluations and the run stops",
    )
    p.add_argument(
        "--ga-seeds",
        type=positive_int,
        default=2,
        help="GA runs per trial (seeds 0..N-1, the same in every trial)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="base seed of the samplers")
    p.add_argument("--study-name", default=None, help="study name (default: ga-<problem>)")
    p.add_argument(
        "--storage",
        default=None,
        help="Optuna storage URL (e.g. postgresql://user:pw@host/db) or a journal file "
        "path; default <out>/<study>/journal.log",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output root directory")
    p.add_argument(
        "--multi-objective",
        action="store_true",
        help="minimise (score, wall seconds) jointly; disables pruning",
    )
    p.add_argument("--no-prune", action="store_true", help="do not prune trials")
    p.add_argument(
        "--dt",
        type=positive_float,
        default=0.01,
        help="sample time of the paper data for the quadrotor problem, s",
    )
    p.add_argument(
        "--data",
        type=existing_file,
        default=None,
        help="quadrotor: tune on this data set (.parquet/.csv, the experiments.simulate schema) "
        "instead of the paper's simulated data",
    )
    p.add_argument(
        "--backend",
        choices=["serial", "process", "ray"],
        default="ray",
        help="how trial workers run (each trial's GA evaluates serially in its worker)",
    )
    p.add_argument("--workers", type=positive_int, default=2, help="parallel trial workers")
    p.add_argument(
        "--ray-address",
        default=None,
        help="Ray cluster to run on (auto, host:port, ray://host:port); default a "
        "private local Ray with --workers CPUs",
    )
    p.add_argument(  # fault injection for the fault tests (experiments._faults); not for users
        "--fault", type=_fault, action="append", default=[], help=argparse.SUPPRESS
    )
    return p


def _fault(text: str) -> tuple[str, str]:
    kind, sep, path = text.partition("=")
    if not sep or kind not in FAULT_KINDS or not path:
        raise argparse.ArgumentTypeError(
            f"expected KIND=PATH with KIND in {FAULT_KINDS}; got {text!r}"
        )
    return kind, path


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study_name = args.study_name or f"ga-{args.problem}"
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", study_name):
        raise UserError(
            f"--study-name {study_name!r} must use letters, digits, '.', '_' or '-' only "
            "(it names a directory)"
        )
    out_dir = args.out / study_name
    storage = args.storage or str((out_dir / "journal.log").resolve())
    if not is_url(storage):
        storage = str(Path(storage).resolve())
    options: dict = {}
    if args.data is not None:
        if args.problem != "quadrotor":
            raise UserError(f"--data is for the quadrotor problem; --problem is {args.problem!r}")
        from problems.quadrotor.data import data_digest, dataset_arrays, load_dataset

        data = load_dataset(args.data)  # a bad file is a one-line error here, not in every trial
        options["data_path"] = str(Path(args.data).resolve())
        # recorded in the study: a different file behind the same path is refused
        options["data_sha256"] = data_digest(*dataset_arrays(data))
    elif args.problem == "quadrotor":
        options["dt"] = args.dt
    settings = SweepSettings(
        study_name=study_name,
        storage=storage,
        problem=args.problem,
        generations=args.generations,
        budget=args.budget,
        ga_seeds=tuple(range(args.ga_seeds)),
        seed=args.seed,
        multi_objective=args.multi_objective,
        prune=not args.no_prune,
        problem_options=options,
        faults=tuple(args.fault),
    )
    print(
        f"study {study_name!r} on {args.problem}: adding {args.trials} trial(s) with "
        f"{args.workers} {args.backend} worker(s); storage {redact_url(storage)}",
        flush=True,
    )
    start = time.perf_counter()
    for line in prepare_study(settings):
        print(line, file=sys.stderr, flush=True)
    try:
        run_tasks(settings, args.trials, args.workers, args.backend, args.ray_address, verbose=True)
    except BaseException:
        # Interrupted (Ctrl-C, SIGTERM) or a backend gave up: the unfinished trials are marked
        # FAIL already; write the outputs for the trials that did finish, then stop.
        best = write_outputs(open_study(settings, create=False), out_dir, settings)
        print(
            f"stopped early: outputs for {best['n_trials']} finished trial(s) {best['states']} "
            f"written to {out_dir}/",
            file=sys.stderr,
            flush=True,
        )
        raise
    best = write_outputs(open_study(settings, create=False), out_dir, settings)
    _print_summary(best, args.problem, out_dir, time.perf_counter() - start)
    return 0


def _print_summary(best: dict, problem: str, out_dir: Path, seconds: float) -> None:
    print(
        f"{best['n_trials']} trial(s) in the study: {best['states']}; this run took {seconds:.1f} s"
    )
    if "best_params" in best:
        print(f"best trial #{best['best_trial']}: {score_name(problem)} = {best['best_value']:.4f}")
        for k, v in best["best_params"].items():
            print(f"  {k:26s} {v}")
    elif "best_trials" in best:
        print(f"{len(best['best_trials'])} Pareto-optimal trial(s) (score, wall seconds):")
        for t in best["best_trials"]:
            print(f"  #{t['number']}: {t['values']}")
    else:
        print("no trial completed yet")
    print(
        f"outputs in {out_dir}/ (trials.parquet, best.json, importances.csv, history.png, "
        "importances.png)"
    )


if __name__ == "__main__":
    run_main(main)
