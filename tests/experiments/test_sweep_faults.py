"""Sweep trials under faults: killed workers, a killed driver, SIGINT / SIGTERM, the budget.

Faults are injected with marker files (:mod:`experiments._faults`): the first trial to claim the
marker SIGKILLs its own process or hangs. Budgets are tiny (ZDT1, a few generations).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import optuna
import pandas as pd
import pytest

from experiments import _sweep_trials, sweep

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--problem", "zdt1", "--generations", "2", "--budget", "60", "--ga-seeds", "1"]
COMPLETE, FAIL = optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL


def _env():
    return {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}


def _run(args):
    return subprocess.run(
        [sys.executable, "-m", "experiments.sweep", *args],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )


def _settings(tmp_path: Path, **kw) -> sweep.SweepSettings:
    base = dict(
        study_name=f"t-{uuid.uuid4().hex[:8]}",
        storage=str(tmp_path / "journal.log"),
        problem="zdt1",
        generations=2,
        budget=60,
        ga_seeds=(0,),
    )
    return sweep.SweepSettings(**{**base, **kw})


def _marker(tmp_path: Path, name: str = "fault") -> Path:
    path = tmp_path / name
    path.write_text("")
    return path


def _claimed(marker: Path) -> dict:
    return json.loads(Path(f"{marker}.claimed").read_text())


@pytest.mark.parametrize("backend", ["process", "ray"])
def test_a_killed_worker_reruns_the_same_trial(tmp_path, backend, request):
    if backend == "ray":
        request.getfixturevalue("ray_session")
    marker = _marker(tmp_path)
    settings = _settings(tmp_path, faults=(("kill", str(marker)),))
    study = sweep.run_sweep(settings, trials=3, workers=2, backend=backend)
    killed = _claimed(marker)
    assert len(study.trials) == 3, "a retried task must not add a trial"
    assert [t.state for t in study.trials] == [COMPLETE] * 3
    again = study.trials[killed["number"]]
    assert again.params == killed["params"]  # the killed configuration itself was evaluated
    assert again.user_attrs["attempts"] == 2
    assert again.user_attrs["worker_process"]["pid"] != killed["pid"]
    assert sorted(t.user_attrs["task"] for t in study.trials) == [0, 1, 2]


class _WorkerDied(BaseException):
    """The worker's death: nothing after the point where it is raised runs in that attempt."""


class _DiesAfterStartingATrial:
    """A storage whose worker dies right after the one call that makes a trial RUNNING returns:
    creating a trial (``kind="create"``) or claiming a queued one (``kind="claim"``), the first
    time only. This is the moment when a rebuilt process pool terminated the other worker in
    CI (4 trials instead of 3)."""

    def __init__(self, inner, armed: dict, died=_WorkerDied):
        self._inner, self._armed, self._died = inner, armed, died

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def _maybe_die(self, kind: str) -> None:
        if self._armed.pop(kind, False):
            raise self._died

    def create_new_trial(self, study_id, template_trial=None):
        trial_id = self._inner.create_new_trial(study_id, template_trial)
        if template_trial is None or template_trial.state == optuna.trial.TrialState.RUNNING:
            self._maybe_die("create")
        return trial_id

    def set_trial_state_values(self, trial_id, state, values=None):
        changed = self._inner.set_trial_state_values(trial_id, state, values)
        if state == optuna.trial.TrialState.RUNNING and changed:
            self._maybe_die("claim")
        return changed


def _retrying_map_tasks(fn, calls, backend="serial", workers=1, address=None, on_result=None):
    """map_tasks as the process pool and Ray behave when a worker dies: the task runs again."""
    results = []
    for args in calls:
        try:
            results.append(fn(*args))
        except _WorkerDied:
            results.append(fn(*args))
    return results


def _dying_storages(monkeypatch, kind: str, died=_WorkerDied) -> None:
    armed = {kind: True}
    real = _sweep_trials.make_storage
    monkeypatch.setattr(
        _sweep_trials,
        "make_storage",
        lambda url: _DiesAfterStartingATrial(real(url), armed, died),
    )


@pytest.mark.parametrize("storage", ["journal", "sqlite"])
@pytest.mark.parametrize("kind", ["create", "claim"])
def test_a_worker_dying_as_its_trial_starts_reruns_that_trial(tmp_path, monkeypatch, kind, storage):
    """A task's trial is never in the storage without its task being known: the re-run of a
    worker that died right after its trial was created (or the queued default configuration
    claimed) evaluates that trial, and no trial is left RUNNING."""
    url = f"sqlite:///{tmp_path}/optuna.db" if storage == "sqlite" else str(tmp_path / "j.log")
    settings = _settings(tmp_path, storage=url)
    _dying_storages(monkeypatch, kind)
    monkeypatch.setattr(_sweep_trials, "map_tasks", _retrying_map_tasks)
    study = sweep.run_sweep(settings, trials=3, workers=1, backend="serial")
    assert len(study.trials) == 3, "a re-run task must not add a trial"
    assert [t.state for t in study.trials] == [COMPLETE] * 3
    assert sorted(t.user_attrs["task"] for t in study.trials) == [0, 1, 2]
    assert len({t.user_attrs["task_key"] for t in study.trials}) == 3
    # serial: task 0 claims the queued default configuration (trial 0), task 1 creates trial 1
    died = 0 if kind == "claim" else 1
    assert [t.user_attrs["attempts"] for t in study.trials] == [
        2 if n == died else 1 for n in range(3)
    ]
    assert study.trials[0].user_attrs["baseline"] == "nemes2016"
    assert study.trials[0].params == sweep.baseline_params(settings.spec)


def test_a_sweep_interrupted_as_a_trial_is_claimed_leaves_no_running_trial(tmp_path, monkeypatch):
    settings = _settings(tmp_path)
    _dying_storages(monkeypatch, "claim", died=KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(settings, trials=2, workers=1, backend="serial")
    (trial,) = sweep.open_study(settings, create=False).trials
    assert trial.state == FAIL and "interrupted" in trial.user_attrs["error"]
    assert trial.user_attrs["baseline"] == "nemes2016"


def test_a_killed_driver_leaves_no_running_trial_behind(tmp_path):
    marker = _marker(tmp_path)
    common = [*TINY, "--task-backend", "serial", "--out", str(tmp_path)]
    proc = _run([*common, "--trials", "2", "--fault", f"kill={marker}"])
    assert proc.returncode == -signal.SIGKILL  # serial: the trial runs in the driver
    killed = _claimed(marker)
    proc = _run([*common, "--trials", "1", "--resume"])
    assert proc.returncode == 0, proc.stderr
    assert f"trial {killed['number']} was left RUNNING" in proc.stderr
    trials = pd.read_parquet(tmp_path / "ga-zdt1" / "trials.parquet")
    assert list(trials["state"]) == ["FAIL", "COMPLETE"]
    assert "worker process" in trials["user_attrs_error"].iloc[0]
    assert "is gone" in trials["user_attrs_error"].iloc[0]
    params = trials.filter(like="params_")
    assert params.iloc[1].equals(params.iloc[0])  # re-queued with the same parameters
    best = json.loads((tmp_path / "ga-zdt1" / "best.json").read_text())
    assert best["n_trials"] == 2 and best["states"] == {"COMPLETE": 1, "FAIL": 1}
    assert "running_trials_not_counted" not in best


def test_a_live_running_trial_is_not_stale(tmp_path):
    settings = _settings(tmp_path)
    study = sweep.open_study(settings, create=True)
    trial = study.ask()  # a trial this (live) process is running
    trial.set_user_attr("worker_process", sweep.this_process())
    assert sweep.prepare_study(settings) == []
    best = sweep.write_outputs(sweep.open_study(settings, create=False), tmp_path / "o", settings)
    assert best["n_trials"] == 0 and best["running_trials_not_counted"] == [0]


def _as_in_a_terminal() -> None:
    """Popen preexec: the default SIGINT / SIGTERM dispositions and no blocked signals, as a
    command started from a terminal has. A test run started in the background (``cmd &``,
    ``nohup``) ignores SIGINT, and that disposition is inherited across exec, so without this the
    sweep would never see the Ctrl-C the test sends."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_SETMASK, [])


@pytest.mark.parametrize(
    ("backend", "sig"),
    [("ray", signal.SIGINT), ("ray", signal.SIGTERM), ("process", signal.SIGINT)],
)
def test_an_interrupted_sweep_writes_outputs_for_finished_trials(tmp_path, backend, sig):
    marker = _marker(tmp_path)
    args = [*TINY, "--task-backend", backend, "--task-workers", "2", "--trials", "3"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments.sweep", *args, "--out", str(tmp_path)]
        + ["--fault", f"hang={marker}"],
        cwd=ROOT,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_in_a_terminal,
    )
    try:
        finished = 0
        deadline = time.monotonic() + 300  # generous: the machine may be loaded
        while finished < 2 and time.monotonic() < deadline:  # one worker hangs, the other works
            line = proc.stdout.readline()
            finished += ": COMPLETE" in line or ": PRUNED" in line
        assert finished == 2
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    # SIGTERM: 143 when our handler sees it; Ray's core worker sometimes turns it into a
    # KeyboardInterrupt first (then 130). Either way: a clean stop, outputs written.
    assert proc.returncode in ({130, 128 + sig} if sig == signal.SIGTERM else {130}), err
    assert "Traceback" not in err and "SIGTERM received" not in err and "*** " not in err
    trials = pd.read_parquet(tmp_path / "ga-zdt1" / "trials.parquet")
    assert sorted(trials["state"]) == ["COMPLETE", "COMPLETE", "FAIL"]
    hung = trials[trials["number"] == _claimed(marker)["number"]].iloc[0]
    assert hung["state"] == "FAIL" and "interrupted" in hung["user_attrs_error"]
    best = json.loads((tmp_path / "ga-zdt1" / "best.json").read_text())
    assert best["n_trials"] == 3 and "best_trial" in best


def test_no_trial_evaluates_more_than_the_budget(tmp_path, monkeypatch):
    """The smallest population the search space has (1 island of 10) exceeds a budget of 7."""
    counts: dict[int, int] = {}

    class Counting:
        def __init__(self, inner):
            self.inner = inner
            self.rows = 0
            # a serial number, not id(self): a finished trial's problem is freed, and the next
            # trial's can be allocated at the same address
            self.number = len(counts)
            counts[self.number] = 0

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def evaluate(self, genes):
            self.rows += len(genes)
            counts[self.number] = self.rows
            return self.inner.evaluate(genes)

    real = _sweep_trials.build_problem
    monkeypatch.setattr(_sweep_trials, "build_problem", lambda *a, **k: Counting(real(*a, **k)))
    settings = _settings(tmp_path, budget=7, generations=4, prune=False)
    study = sweep.run_sweep(settings, trials=3, workers=1, backend="serial")
    assert len(counts) == 3 and all(n == 7 for n in counts.values())
    for t in study.trials:
        assert t.state == COMPLETE
        assert t.params["islands"] * t.params["island_size"] > 7
        assert t.user_attrs["evaluations_seed0"] == 7


def test_budget_larger_than_a_generation_stops_within_it(tmp_path, monkeypatch):
    seen = []
    real = _sweep_trials.build_problem

    def spy(*a, **k):
        problem = real(*a, **k)
        original = problem.evaluate

        def evaluate(genes):
            seen.append(len(genes))
            return original(genes)

        problem.evaluate = evaluate
        return problem

    monkeypatch.setattr(_sweep_trials, "build_problem", spy)
    settings = _settings(tmp_path, budget=95, generations=30, prune=False)
    study = sweep.run_sweep(settings, trials=2, workers=1, backend="serial")
    assert all(t.user_attrs["evaluations_seed0"] <= 95 for t in study.trials)
    assert sum(seen) <= 2 * 95
