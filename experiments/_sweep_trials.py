"""Running the sweep's trials: the objective, one idempotent trial task, and many of them.

Each trial samples a configuration (:mod:`experiments._search_space`), runs the GA on the
problem for each GA seed within the evaluation budget, and returns the mean value over the
seeds (the same GA seeds in every trial: common random numbers); the per-seed values are kept
(user attribute ``scores``) and reported to the pruner with the seeds as its steps. For the
quadrotor identification a seed's value is that of the model ``identify`` would deliver, the
nested final choice (:mod:`experiments._sweep_method`); the chosen chromosome and which
candidate won are kept per seed. The test window is read only by the verdict, after the study
(:mod:`experiments._sweep_verdict`).

Trials run as tasks (:func:`experiments._parallel.map_tasks`), ``workers`` at a time; each task
opens the study in the storage and runs one trial with :func:`run_trial`: a queued trial the
driver handed it, or one it creates (:mod:`experiments._sweep_claims`: either way the trial's
task is known from the moment the trial exists, so a re-run of the task finds it).
"""

from __future__ import annotations

import math
import sys
import time
import uuid
from collections.abc import Callable
from typing import Any

import numpy as np

from experiments._budget import run_within_budget
from experiments._faults import inject_faults
from experiments._parallel import map_tasks, one_blas_thread
from experiments._search_space import suggest
from experiments._storage import make_storage
from experiments._sweep_claims import (
    claim_queued_trial,
    create_task_trial,
    set_labels,
    task_trial,
    trial_task_key,
)
from experiments._sweep_sampler import sweep_sampler
from experiments._sweep_study import SweepSettings, open_study, prepare_study
from experiments._trial_liveness import heartbeat, this_process, trial_id

__all__ = ["build_problem", "run_sweep", "run_tasks", "run_trial", "trial_line"]


def build_problem(settings: SweepSettings, tuned: dict) -> Any:
    """The problem of a trial: the settings' spec built with the trial's tuned options."""
    return settings.spec.build(tuned)


class _SeedRunner:
    """One trial's GA runs, seed by seed: ``run(seed) -> (value, record)``.

    For a problem that tunes the method (the quadrotor identification), the GA runs on the
    trial's nested-choice GA (:class:`~problems.quadrotor.greybox_ga.GreyBoxGA` or
    :class:`~problems.quadrotor.smooth_ga.SmoothGA`) from its reference's points, and
    a seed's value is the nested final choice's outer-part error
    (:func:`experiments._sweep_method.nested_value`); for the others, the problem's score of
    the final front.
    """

    def __init__(self, settings: SweepSettings, config: Any, options: dict) -> None:
        from experiments._search_space import split_options

        self.settings, self.config = settings, config
        spec = settings.spec
        tuned, method = split_options(options)
        self.smooth_ga = None
        if getattr(spec, "tunes_method", False):
            from experiments._sweep_method import nested_ga_for

            train, _ = spec.datasets()
            source = spec.case_name or str(spec.options["data_path"])
            self.smooth_ga = nested_ga_for(train, method, tuned, source, spec.sweep_method)
            self.problem = self.smooth_ga.problem
            self.reference_mse = self.smooth_ga.reference_outer_mse()
        else:
            self.problem = build_problem(settings, tuned)

    def run(self, ga_seed: int) -> tuple[float, dict]:
        s = self.settings
        sg = self.smooth_ga
        result, used = run_within_budget(
            self.problem,
            self.config,
            s.generations,
            s.budget,
            ga_seed,
            initial_genes=None if sg is None else sg.initial_genes,
        )
        record: dict[str, Any] = {"evaluations": int(used)}
        if sg is None:
            return s.spec.score(self.problem, result.front_objectives), record
        from experiments._sweep_method import nested_value

        value, chosen, genes = nested_value(
            sg, result.front_genes, result.front_objectives, self.reference_mse
        )
        record.update(chosen=chosen, genes=genes)
        return value, record


def _objective(settings: SweepSettings) -> Callable:
    import optuna

    spec = settings.spec

    def objective(trial):
        if trial.number in settings.fail_trials:
            raise RuntimeError(f"trial {trial.number} was asked to fail (fail_trials)")
        config, options = suggest(trial, spec)
        trial.set_user_attr("config", config.to_dict())
        inject_faults(settings.faults, trial)
        start, cpu = time.perf_counter(), time.process_time()
        runner = _SeedRunner(settings, config, options)
        reporting = settings.prune and not settings.multi_objective
        # the default configuration reports (the pruner compares with it) but is never pruned:
        # it is the reference of the verdict
        prunable = reporting and "baseline" not in trial.user_attrs
        values, chosen, genes = [], [], []
        for k, ga_seed in enumerate(settings.ga_seeds):
            value, record = runner.run(ga_seed)
            values.append(float(value))
            trial.set_user_attr(f"evaluations_seed{ga_seed}", record["evaluations"])
            if "chosen" in record:
                chosen.append(record["chosen"])
                genes.append(record["genes"])
            trial.set_user_attr("scores", values)  # per GA seed, kept as they come
            # the seeds are the pruner's steps: the running mean after each GA seed (common
            # random numbers: every trial has the same seeds in the same order)
            mean = float(np.mean(values))
            if reporting and math.isfinite(mean):
                trial.report(mean, k)
                if prunable and k + 1 < len(settings.ga_seeds) and trial.should_prune():
                    raise optuna.TrialPruned(f"pruned after GA seed {ga_seed}")
        wall = time.perf_counter() - start
        trial.set_user_attr("wall_seconds", wall)
        trial.set_user_attr("cpu_seconds", time.process_time() - cpu)  # this worker's CPU
        if chosen:
            trial.set_user_attr("chosen", chosen)  # "ga" or the reference's name, per seed
            trial.set_user_attr("model_genes", genes)  # the nested choice's chromosomes
        value = float(np.mean(values))
        if settings.multi_objective:
            return value, wall
        return value

    return objective


def run_trial(
    settings: SweepSettings, task: int, run_id: str = "", queued: int | None = None
) -> str:
    """Task entry point: open the study, run one trial, return a one-line report of it.

    The command submits one task per trial and lets the backend run ``workers`` of them at a
    time, so a slow trial never leaves another worker idle. A task is idempotent: its trial
    carries the key ``<run_id>/<task>`` (user attribute ``task_key``), so when a backend re-runs
    the task because its worker process died, the re-run finds that trial and evaluates the
    *same* trial again (same number, same parameters) instead of creating a new one; a trial
    that had already finished is only reported. The trial never exists without its key being
    known, whenever the worker dies (:mod:`experiments._sweep_claims`).

    Args:
        settings: the sweep.
        task: the task's index in its run.
        run_id: the run's id (``""``: no key, the task is not idempotent).
        queued: number of a queued (WAITING) trial the driver handed to this task: the task
            claims it, or creates a trial of its own if another sweep claimed it first.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = make_storage(settings.storage)
    sampler = sweep_sampler(settings.seed, settings.multi_objective)
    study = open_study(settings, create=False, sampler=sampler, storage=storage)
    key = f"{run_id}/{task}" if run_id else ""
    process = this_process()
    labels = {
        "task_key": key,
        "task": task,
        "worker": f"{process['host']}:{process['pid']}",
        "worker_process": process,
        "attempts": 1,
    }
    earlier = task_trial(study.get_trials(deepcopy=False), key)
    if earlier is not None and earlier.state.is_finished():
        return trial_line(earlier)
    if earlier:  # RUNNING: the process that ran this task died, and the backend re-ran it
        sampler.before_trial(study, earlier)
        storage_id = trial_id(storage, study, earlier.number)
        labels["attempts"] = int(earlier.user_attrs.get("attempts", 1)) + 1
        set_labels(storage, storage_id, labels)
    else:
        storage_id = None
        if queued is not None:
            storage_id = trial_id(storage, study, queued)
            if not claim_queued_trial(storage, storage_id, labels):
                storage_id = None
        if storage_id is None:
            study_id = storage.get_study_id_from_name(study.study_name)
            storage_id = create_task_trial(storage, study_id, labels)
    # the study reads an RDB storage through a cache of its own, which must know the trial
    # before a parameter is set on it: one read of the study's trials fills it
    study.get_trials(deepcopy=False)
    trial = optuna.trial.Trial(study, storage_id)
    objective = _objective(settings)
    with heartbeat(storage, storage_id), one_blas_thread():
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
    return trial_line(study.trials[trial.number])  # a study's trials are listed by number


def trial_line(trial) -> str:
    """One line about a finished trial: number, worker, state, value, error, duration."""
    value = "" if trial.values is None else f" value {', '.join(f'{v:.4g}' for v in trial.values)}"
    error = f" ({trial.user_attrs['error']})" if "error" in trial.user_attrs else ""
    seconds = trial.duration.total_seconds() if trial.duration else float("nan")
    where = trial.user_attrs.get("worker", "?")
    baseline = f" [{trial.user_attrs['baseline']}]" if "baseline" in trial.user_attrs else ""
    return (
        f"trial {trial.number}{baseline} ({where}): {trial.state.name}{value}{error} "
        f"in {seconds:.1f} s"
    )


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
    import optuna

    run_id = uuid.uuid4().hex[:12]
    # each queued trial (the default configuration, re-queued parameters) is handed to one task
    # of this run, in number order, as Study.ask would pop them (experiments._sweep_claims)
    waiting = open_study(settings, create=False).get_trials(
        deepcopy=False, states=(optuna.trial.TrialState.WAITING,)
    )
    queued = sorted(t.number for t in waiting)
    calls = [(settings, k, run_id, queued[k] if k < len(queued) else None) for k in range(trials)]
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
        if str(trial_task_key(t)).startswith(f"{run_id}/"):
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
    stderr), and the default configuration is enqueued as the first trial of a new study. With
    ``verbose``, a line per trial is printed as it finishes.
    """
    for line in prepare_study(settings):
        print(line, file=sys.stderr, flush=True)
    run_tasks(settings, trials, workers, backend, address, verbose)
    return open_study(settings, create=False)
