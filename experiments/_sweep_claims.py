"""Which trial a sweep task runs: its trial is never in the storage without a known owner.

A sweep task is idempotent (:func:`experiments._sweep_trials.run_trial`): its trial carries the
task's key ``<run_id>/<task>``, so a re-run of a task whose worker died finds that trial again.
For that to hold when a worker dies at *any* moment, no trial may ever be in the storage without
a way to tell which task it belongs to:

* a new trial is created in one storage call with its labels (``task_key``, ``task``, the worker's
  identity, ``attempts``) already among its user attributes
  (:func:`create_task_trial`: ``storage.create_new_trial`` from a RUNNING template, the way
  ``Study.add_trial`` creates a trial); ``study.ask()`` followed by ``set_user_attr`` leaves a
  trial without a key between the two calls;
* a queued trial (WAITING: the default configuration, re-queued parameters) can only be claimed
  by Optuna's compare-and-set from WAITING to RUNNING (what ``Study.ask`` does), and no storage
  call claims a trial and sets an attribute at once. So the claimant writes its key on the trial
  *before* claiming it, under a system attribute of its own (``sweep:claim:<key>``: several
  claimants never overwrite each other, and trials.parquet shows user attributes only), and a claimant that loses records so (value ``lost``)
  (:func:`claim_queued_trial`). The driver hands each queued trial to one task of its run, so
  within a run a queued trial has one claimant; :func:`trial_task_key` then names the owner of a
  claimed trial even before its ``task_key`` is written.

Only the sweep's own tasks may pop a sweep study's queued trials: code calling ``study.ask()`` on
the same study claims them without writing a claim first.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

__all__ = [
    "CLAIM_PREFIX",
    "LOST",
    "claim_queued_trial",
    "create_task_trial",
    "set_labels",
    "task_trial",
    "trial_task_key",
]

#: System attribute ``CLAIM_PREFIX + task_key``: that task is claiming (or claimed) the trial.
CLAIM_PREFIX = "sweep:claim:"
#: The value of a claim whose task lost the claim to another.
LOST = "lost"


def trial_task_key(trial) -> str | None:
    """The key of the task that owns ``trial`` (a FrozenTrial), or None.

    That is its ``task_key`` user attribute, or, for a claimed queued trial whose claimant died
    before writing it, the key of its only claim that was not lost. A WAITING trial has no owner
    (its claims are intentions); nor has a claimed one whose several claims leave the winner
    unknown (only two sweeps claiming the same trial at once, and the winner dying right after).
    """
    import optuna

    if trial.state == optuna.trial.TrialState.WAITING:
        return None
    key = trial.user_attrs.get("task_key")
    if key:
        return str(key)
    claims = [
        name.removeprefix(CLAIM_PREFIX)
        for name, value in trial.system_attrs.items()
        if name.startswith(CLAIM_PREFIX) and value != LOST
    ]
    return claims[0] if len(claims) == 1 else None


def task_trial(trials: Iterable, key: str):
    """The last of ``trials`` (FrozenTrials, by number) that task ``key`` owns, or None."""
    owned = [t for t in trials if key and trial_task_key(t) == key]
    return max(owned, key=lambda t: t.number) if owned else None


def create_task_trial(storage, study_id: int, labels: Mapping[str, Any]) -> int:
    """Create a RUNNING trial with user attributes ``labels`` in one storage call; its id."""
    import optuna

    template = optuna.trial.create_trial(
        state=optuna.trial.TrialState.RUNNING, user_attrs=dict(labels)
    )
    return storage.create_new_trial(study_id, template_trial=template)


def claim_queued_trial(storage, trial_id: int, labels: Mapping[str, Any]) -> bool:
    """Claim the WAITING trial ``trial_id`` for the task ``labels["task_key"]``.

    The claim is written first, then the trial is set RUNNING (compare-and-set: exactly one
    claimant wins), then ``labels`` are written, ``task_key`` first.

    Returns:
        True if this task now runs the trial; False if another claimant took it first or it has
        already finished (the task then creates a trial of its own).
    """
    import optuna

    name = CLAIM_PREFIX + str(labels["task_key"])
    if storage.get_trial(trial_id).state != optuna.trial.TrialState.WAITING:
        return False  # taken already: write nothing on another task's trial
    try:
        storage.set_trial_system_attr(trial_id, name, labels.get("worker_process"))
        if not storage.set_trial_state_values(trial_id, state=optuna.trial.TrialState.RUNNING):
            storage.set_trial_system_attr(trial_id, name, LOST)
            return False
    except optuna.exceptions.UpdateFinishedTrialError:
        return False
    set_labels(storage, trial_id, labels)
    return True


def set_labels(storage, trial_id: int, labels: Mapping[str, Any]) -> None:
    """Write ``labels`` as user attributes of trial ``trial_id``, ``task_key`` first."""
    for name in sorted(labels, key=lambda n: n != "task_key"):
        storage.set_trial_user_attr(trial_id, name, labels[name])
