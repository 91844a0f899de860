"""The sweep's outputs: trials table, best.json (with the verdict), importances, plots.

``best.json`` holds the best trial (parameters, full GA configuration, per-seed values), the
default configuration's (the :data:`~experiments._search_space.BASELINE_PRESET` trial the
study starts with), the study's trial counts, the best value after each number of finished
trials, the parameter importances once the study has :data:`MIN_TRIALS_FOR_IMPORTANCES`
complete trials (a note saying so before), for a multi-objective study the Pareto set of
(value, wall seconds), and, for a quadrotor case, the verdict
(:mod:`experiments._sweep_verdict`: best and default re-run on fresh seeds, judged on the
test window with a paired test).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from experiments._results import (
    atomic_write_figure,
    atomic_write_json,
    atomic_write_parquet,
    atomic_write_text,
)
from experiments._search_space import BASELINE_PRESET, baseline_params
from experiments._storage import redact_url
from experiments._sweep_study import SweepSettings

__all__ = [
    "MIN_TRIALS_FOR_IMPORTANCES",
    "baseline_trial",
    "best_so_far",
    "print_summary",
    "write_outputs",
]

#: Trial states that are no result (yet): never counted in ``n_trials``.
_NOT_RESULTS = ("RUNNING", "WAITING")
#: Complete trials needed before parameter importances are computed: with fewer, PED-ANOVA's
#: ranking of some 20 parameters is noise (each parameter's top-quantile split holds a
#: handful of trials).
MIN_TRIALS_FOR_IMPORTANCES = 30


def best_so_far(study) -> list[list[float]]:
    """``[[k, best value among the first k finished trials], ...]`` in trial-number order, one
    entry per completed trial (single-objective studies)."""
    import optuna

    finished = [t for t in study.trials if t.state.is_finished()]
    curve, best = [], np.inf
    for k, t in enumerate(finished, start=1):
        if t.state == optuna.trial.TrialState.COMPLETE:
            best = min(best, t.value)
            curve.append([k, float(best)])
    return curve


def baseline_trial(study, settings: SweepSettings):
    """The study's complete trial of the default configuration, or None."""
    import optuna

    params = baseline_params(settings.spec)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    for t in complete:
        if t.user_attrs.get("baseline") == BASELINE_PRESET:
            return t
    for t in complete:  # e.g. re-queued after its first run was killed
        if t.params == params:
            return t
    return None


def _trial_summary(t) -> dict[str, Any]:
    return {
        "number": t.number,
        "values": t.values,
        "params": t.params,
        "config": t.user_attrs.get("config"),
        "scores": t.user_attrs.get("scores"),
        "chosen": t.user_attrs.get("chosen"),
        "wall_seconds": t.user_attrs.get("wall_seconds"),
    }


def write_outputs(
    study, out_dir: Path, settings: SweepSettings, verdict: Mapping | None = None
) -> dict:
    """Write trials.parquet, best.json, importances.csv and the figures; returns best.json's
    dict (with ``verdict`` when given)."""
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

    spec = settings.spec
    states = {s.name: 0 for s in optuna.trial.TrialState}
    running, waiting = [], []
    for t in study.trials:
        if t.state == optuna.trial.TrialState.RUNNING:  # not a result: never counted
            running.append(t.number)
        elif t.state == optuna.trial.TrialState.WAITING:
            waiting.append(t.number)
        else:
            states[t.state.name] += 1
    best: dict[str, Any] = {
        "study_name": settings.study_name,
        "storage": redact_url(settings.storage),
        **spec.to_dict(),
        "score": spec.score_name,
        "generations": settings.generations,
        "budget": settings.budget,
        "ga_seeds": list(settings.ga_seeds),
        "n_trials": sum(states.values()),
        "states": {k: v for k, v in states.items() if v},
    }
    if spec.label:
        best["problem_label"] = spec.label
    if running:  # trials of a concurrent sweep still running (stale ones were failed first)
        best["running_trials_not_counted"] = running
    if waiting:
        best["waiting_trials_not_counted"] = waiting
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if settings.multi_objective:
        # the Pareto set of (value, wall seconds), cheapest first: the configurations among
        # which a user with a time budget chooses
        pareto = sorted(study.best_trials, key=lambda t: (t.values[1], t.values[0]))
        best["pareto_objectives"] = [spec.score_name, "wall seconds"]
        best["best_trials"] = [_trial_summary(t) for t in pareto]
    elif complete:
        b = study.best_trial
        best.update(
            best_trial=b.number,
            best_value=b.value,
            best_params=b.params,
            best_config=b.user_attrs.get("config"),
            best_scores=b.user_attrs.get("scores"),
            best_chosen=b.user_attrs.get("chosen"),
            best_so_far=best_so_far(study),
        )
        baseline = baseline_trial(study, settings)
        if baseline is not None:
            best["default_trial"] = baseline.number
            best["default_value"] = baseline.value
            best["default_scores"] = baseline.user_attrs.get("scores")
            best["default_params"] = baseline.params
    if verdict is not None:
        best["verdict"] = dict(verdict)
    importances: dict[str, float] = {}
    if settings.multi_objective:
        best["importances_note"] = "not computed for a multi-objective study"
    elif len(complete) < MIN_TRIALS_FOR_IMPORTANCES:
        best["importances_note"] = (
            f"not computed: {len(complete)} complete trial(s), at least "
            f"{MIN_TRIALS_FOR_IMPORTANCES} needed for importances that are not noise"
        )
    else:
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
    ax.set_ylabel(settings.spec.score_name)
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


def print_summary(best: dict, settings: SweepSettings, out_dir: Path, seconds: float) -> None:
    """The printed summary of a sweep run (best trial, verdict, where outputs are)."""
    spec = settings.spec
    print(
        f"{best['n_trials']} trial(s) in the study: {best['states']}; this run took {seconds:.1f} s"
    )
    if spec.label:
        print(f"problem {spec.name}: {spec.label}")
    if "best_params" in best:
        print(f"best trial #{best['best_trial']}: {spec.score_name} = {best['best_value']:.4f}")
        if "default_value" in best:
            print(
                f"default configuration ({BASELINE_PRESET}, trial #{best['default_trial']}): "
                f"{spec.score_name} = {best['default_value']:.4f}"
            )
        for k, v in best["best_params"].items():
            print(f"  {k:26s} {v}")
    elif "best_trials" in best:
        print(
            f"{len(best['best_trials'])} Pareto-optimal trial(s) ({spec.score_name}, wall "
            "seconds), cheapest first:"
        )
        for t in best["best_trials"]:
            print(f"  #{t['number']}: {t['values'][0]:.4g}, {t['values'][1]:.1f} s")
    else:
        print("no trial completed yet")
    if "importances_note" in best:
        print(f"importances {best['importances_note']}")
    verdict = best.get("verdict")
    if verdict is not None:
        from experiments._sweep_verdict import verdict_lines

        lines = verdict_lines(verdict) if "cases" in verdict else [verdict["summary"]]
        for line in lines:
            print(line)
    print(
        f"outputs in {out_dir}/ (trials.parquet, best.json, importances.csv, history.png, "
        "importances.png)"
    )
