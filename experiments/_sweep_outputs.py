"""The sweep's outputs: trials table, best.json (with the test-window report), importances, plots.

``best.json`` holds the best trial (parameters, full GA configuration, per-seed scores), the
study's trial counts, the best value after each number of finished trials, the parameter
importances, and, for a problem with a test window, the test-window report: the test-window
error of the best trial's identified models next to the default configuration's (the
:data:`~experiments._search_space.BASELINE_PRESET` trial the study starts with), on the same
case and budget, and their ratio (:mod:`experiments.model_assessment`).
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

__all__ = ["best_so_far", "print_summary", "test_window_report", "write_outputs"]

#: Trial states that are no result (yet): never counted in ``n_trials``.
_NOT_RESULTS = ("RUNNING", "WAITING")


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


def _baseline_trial(study, settings: SweepSettings):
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


def _tuned(trial) -> dict[str, Any]:
    return {k: trial.params[k] for k in ("refine", "max_nfev") if k in trial.params}


def test_window_report(study, settings: SweepSettings) -> dict[str, Any] | None:
    """The best trial's and the default configuration's test-window errors and their ratio
    (None for a problem without a test window or a multi-objective study)."""
    import optuna

    spec = settings.spec
    if not spec.has_test_window or settings.multi_objective:
        return None
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        return None
    best = study.best_trial
    report: dict[str, Any] = {
        "case": spec.case_name,
        "note": "the test window was not used for tuning; errors are relative RMS torque "
        "errors on it and the worst D(q) entry's error in fractions of max |J|, per GA seed",
        "best": _assessed(spec, best),
    }
    baseline = _baseline_trial(study, settings)
    if baseline is None:
        report["default"] = None
        report["default_missing"] = f"no completed trial of the {BASELINE_PRESET} configuration"
        return report
    report["default"] = {"preset": BASELINE_PRESET, **_assessed(spec, baseline)}
    if "mean_test_relative_rms" in report["best"] and "mean_test_relative_rms" in report["default"]:
        report["ratio_best_to_default"] = (
            report["best"]["mean_test_relative_rms"] / report["default"]["mean_test_relative_rms"]
        )
    return report


def _assessed(spec, trial) -> dict[str, Any]:
    from experiments.model_assessment import assess_genes

    genes = trial.user_attrs.get("model_genes")
    if genes is None:  # a trial recorded before the models were kept
        return {"trial": trial.number, "missing": "the trial recorded no model genes"}
    return {"trial": trial.number, **assess_genes(spec, genes, _tuned(trial))}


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
            best_so_far=best_so_far(study),
        )
        baseline = _baseline_trial(study, settings)
        if baseline is not None:
            best["default_trial"] = baseline.number
            best["default_value"] = baseline.value
        report = test_window_report(study, settings)
        if report is not None:
            best["test_window"] = report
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


def _percent(x: float) -> str:
    return f"{100 * x:.3g} %"


def print_summary(best: dict, settings: SweepSettings, out_dir: Path, seconds: float) -> None:
    """The printed summary of a sweep run (best trial, test-window report, where outputs are)."""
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
        report = best.get("test_window")
        if report is not None and "ratio_best_to_default" in report:
            b = report["best"]
            print(
                f"test window of case {report['case']} (not used for tuning), mean over GA seeds: "
                f"best trial {_percent(b['mean_test_relative_rms'])} relative RMS torque error, "
                f"D(q) error {_percent(b['mean_inertia_worst_scaled'])} of max |J|"
            )
            d = report["default"]
            print(
                f"  default ({BASELINE_PRESET}) {_percent(d['mean_test_relative_rms'])}, "
                f"D(q) error {_percent(d['mean_inertia_worst_scaled'])}; ratio best / "
                f"default {report['ratio_best_to_default']:.3g}"
            )
        elif report is not None:
            print(f"test window: {report.get('default_missing', 'no comparison available')}")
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
