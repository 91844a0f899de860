"""Which task owns a sweep trial: task keys, claims of queued trials, two sweeps on one queue."""

from __future__ import annotations

import uuid
from pathlib import Path

import optuna
import pytest

from experiments import _sweep_trials, sweep
from experiments._sweep_claims import CLAIM_PREFIX, LOST, claim_queued_trial, trial_task_key

RUNNING, WAITING = optuna.trial.TrialState.RUNNING, optuna.trial.TrialState.WAITING
COMPLETE = optuna.trial.TrialState.COMPLETE


def _settings(tmp_path: Path, storage: str | None = None) -> sweep.SweepSettings:
    return sweep.SweepSettings(
        study_name=f"t-{uuid.uuid4().hex[:8]}",
        storage=storage or str(tmp_path / "journal.log"),
        problem="zdt1",
        generations=2,
        budget=60,
        ga_seeds=(0,),
    )


def _trial(state=RUNNING, key=None, claims=None):
    return optuna.trial.create_trial(
        state=state,
        user_attrs={} if key is None else {"task_key": key},
        system_attrs={CLAIM_PREFIX + k: v for k, v in (claims or {}).items()},
    )


@pytest.mark.parametrize(
    ("trial", "owner"),
    [
        (_trial(key="r/1"), "r/1"),
        (_trial(key="r/1", claims={"q/0": {"pid": 1}}), "r/1"),  # its key decides
        (_trial(claims={"r/0": {"pid": 1}}), "r/0"),  # claimed, died before writing its key
        (_trial(claims={"r/0": {"pid": 1}, "q/0": LOST}), "r/0"),  # the other claimant lost
        (_trial(claims={"r/0": {"pid": 1}, "q/0": {"pid": 2}}), None),  # winner unknown
        (_trial(state=WAITING, claims={"r/0": {"pid": 1}}), None),  # not claimed yet
        (_trial(), None),  # popped by code other than the sweep
    ],
)
def test_the_owner_of_a_trial(trial, owner):
    assert trial_task_key(trial) == owner


class _Died(BaseException):
    """A worker's death: nothing after the point where it is raised runs."""


class _Proxy:
    def __init__(self, inner):
        self._inner = inner

    def __getattr__(self, name):
        return getattr(self._inner, name)


class _DiesWritingLabels(_Proxy):
    """The worker dies after claiming a trial, before it writes the trial's ``task_key``."""

    def set_trial_user_attr(self, trial_id, key, value):
        raise _Died


class _AnotherSweepClaimsFirst(_Proxy):
    """Right after this task has written its claim on a queued trial, another sweep's task
    (handed the same trial by its own driver) claims it: ``other`` runs once, there."""

    def __init__(self, inner, other: list):
        super().__init__(inner)
        self._other = other

    def set_trial_system_attr(self, trial_id, key, value):
        self._inner.set_trial_system_attr(trial_id, key, value)
        if key.startswith(CLAIM_PREFIX) and value != LOST and self._other:
            self._other.pop()(trial_id)


def test_a_claimant_dying_before_its_key_keeps_its_trial_when_another_lost(tmp_path, monkeypatch):
    """Sweeps a and b are both handed the queued default configuration; a wins the claim and dies
    before writing its key, b records that it lost and runs a trial of its own, and a's re-run
    finds the default configuration's trial by a's claim and evaluates it: each runs once."""
    settings = _settings(tmp_path)
    sweep.prepare_study(settings)  # the default configuration, queued as trial 0
    real = _sweep_trials.make_storage

    def sweep_a_claims(trial_id):
        labels = {"task_key": "sweep-a/0", "task": 0, "worker_process": sweep.this_process()}
        with pytest.raises(_Died):
            claim_queued_trial(_DiesWritingLabels(real(settings.storage)), trial_id, labels)

    other = [sweep_a_claims]
    monkeypatch.setattr(
        _sweep_trials, "make_storage", lambda url: _AnotherSweepClaimsFirst(real(url), other)
    )
    line_b = _sweep_trials.run_trial(settings, 0, "sweep-b", 0)
    assert not other, "sweep a claimed in the middle of sweep b's claim"
    line_a = _sweep_trials.run_trial(settings, 0, "sweep-a", 0)  # a's task, run again
    study = sweep.open_study(settings, create=False)
    default, own = study.trials
    assert [default.state, own.state] == [COMPLETE, COMPLETE]
    assert default.user_attrs["task_key"] == "sweep-a/0" and default.user_attrs["attempts"] == 2
    assert default.user_attrs["baseline"] == "nemes2016"
    assert default.params == sweep.baseline_params(settings.spec)
    assert default.system_attrs[CLAIM_PREFIX + "sweep-b/0"] == LOST
    assert own.user_attrs["task_key"] == "sweep-b/0" and "baseline" not in own.user_attrs
    assert line_b.startswith("trial 1 ") and line_a.startswith("trial 0 [nemes2016]")


def test_queued_trials_go_to_the_first_tasks_in_number_order(tmp_path):
    settings = _settings(tmp_path, storage=f"sqlite:///{tmp_path}/optuna.db")
    sweep.prepare_study(settings)
    study = sweep.open_study(settings, create=False)
    requeued = {**sweep.baseline_params(settings.spec), "islands": 2, "island_size": 15}
    study.enqueue_trial(requeued, user_attrs={"requeued_from": 7})
    study.enqueue_trial(requeued, user_attrs={"requeued_from": 8})
    sweep.run_tasks(settings, trials=2, workers=1, backend="serial")
    trials = sweep.open_study(settings, create=False).trials
    assert [t.state for t in trials] == [COMPLETE, COMPLETE, WAITING]  # one left for later
    assert [t.user_attrs["task"] for t in trials[:2]] == [0, 1]
    assert trials[0].params == sweep.baseline_params(settings.spec)
    assert trials[1].params == requeued and trials[1].user_attrs["requeued_from"] == 7
